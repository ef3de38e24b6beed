//! Nanoseconds per action of a trained run's Rust policy, batch 1, one thread: the Rust side of
//! `tools/bench_export.sh` (which times the exported C and ONNX Runtime beside it).
//!
//! `cargo run --release --example act_timing -- RUN_DIR [CALLS]`

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().ok_or("usage: act_timing RUN_DIR [CALLS]")?;
    let calls: usize = args.next().map(|c| c.parse()).transpose()?.unwrap_or(200_000);
    let run = regulus::train::run::load_policy(std::path::Path::new(&dir))?;
    let (mut policy, mut env) = (run.policy, run.env);
    let (obs, _) = env.reset(Some(0), &Default::default())?;
    let mut obs = obs.to_vec();
    let state = env.state().to_vec();
    let mut action = vec![0.0; env.action_space().dim()];
    let mut sink = 0.0;
    for _ in 0..calls / 10 {
        policy.act(&obs, &state, &mut action)?;
    }
    let started = Instant::now();
    for k in 0..calls {
        // A different observation each call, as in a control loop.
        obs[0] = (k % 1000) as f64 * 1e-3;
        policy.act(&obs, &state, &mut action)?;
        sink += action[0];
    }
    let ns = started.elapsed().as_secs_f64() * 1e9 / calls as f64;
    println!("{ns:.1} ns per action (checksum {sink:.3})");
    Ok(())
}
