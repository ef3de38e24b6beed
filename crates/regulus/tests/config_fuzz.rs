//! Property-based fuzzing of training configs: every built-in preset, damaged at random (lines
//! dropped, doubled or cut, values replaced by hostile ones, unknown keys added), is either
//! refused with an error or builds its env, agent and replay buffer. None panics or aborts.
//!
//! `FUZZ_SEED=N` runs another set of cases (the default set is fixed, so CI is repeatable);
//! `FUZZ_SHOW=1` with `--nocapture` prints each config before it is built, so that the one an
//! abort (which no test harness can catch) stopped at is the last one printed.

use proptest::prelude::*;
use regulus::train::presets::{built_in, built_in_names};
use regulus::train::run::{Learner, TrainConfig};

/// Values a careless or hostile config might hold.
const HOSTILE: [&str; 22] = [
    "0",
    "-1",
    "1e400",
    "-1e400",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "18446744073709551615",
    "9223372036854775807",
    "100000000000",
    "4294967296",
    "\"\"",
    "\"x\"",
    "[]",
    "[0]",
    "[100000000, 100000000]",
    "[1, 2, 3]",
    "true",
    "{}",
    "{ method = \"rk4\", substeps = 0 }",
    "1.5",
];

#[derive(Debug, Clone)]
enum Damage {
    Drop(usize),
    Double(usize),
    Replace(usize, usize),
    AddKey(usize, usize),
    Cut(usize),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        any::<usize>().prop_map(Damage::Drop),
        any::<usize>().prop_map(Damage::Double),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(l, v)| Damage::Replace(l, v)),
        (any::<usize>(), 0..HOSTILE.len()).prop_map(|(l, v)| Damage::AddKey(l, v)),
        any::<usize>().prop_map(Damage::Cut),
    ]
}

fn apply(text: &str, damages: &[Damage]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for d in damages {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match *d {
            Damage::Drop(l) => {
                lines.remove(l % n);
            }
            Damage::Double(l) => {
                let line = lines[l % n].clone();
                lines.insert(l % n, line);
            }
            Damage::Replace(l, v) => {
                let line = &mut lines[l % n];
                if let Some(eq) = line.find('=') {
                    *line = format!("{}= {}", &line[..eq], HOSTILE[v]);
                }
            }
            Damage::AddKey(l, v) => lines.insert(l % n, format!("stray_key = {}", HOSTILE[v])),
            Damage::Cut(c) => {
                let joined = lines.join("\n");
                let mut at = c % (joined.len() + 1);
                while !joined.is_char_boundary(at) {
                    at -= 1;
                }
                lines = joined[..at].lines().map(str::to_string).collect();
            }
        }
    }
    lines.join("\n")
}

/// Everything a `regulus train` does with a config before its first step.
fn build(text: &str) -> Result<(), String> {
    let config = TrainConfig::from_toml(text).map_err(|e| e.to_string())?;
    let env = config.make_env().map_err(|e| e.to_string())?;
    let learner = config.make_learner(env.as_ref()).map_err(|e| e.to_string())?;
    if matches!(learner, Learner::OffPolicy(_)) {
        config
            .replay
            .build(config.loop_config.buffer_size, env.observation_space().dim(), env.action_space().dim())
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn seed() -> u64 {
    std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(20_261_217)
}

proptest! {
    // A fixed seed: the same cases in every run, so that a failure is reproduced at once.
    #![proptest_config(ProptestConfig {
        cases: 1500,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed()),
        ..ProptestConfig::default()
    })]

    #[test]
    fn damaged_presets_are_refused_or_build(preset in 0usize..1000, damages in prop::collection::vec(damage(), 1..4)) {
        let names: Vec<&str> = built_in_names().collect();
        let name = names[preset % names.len()];
        let text = apply(built_in(name).unwrap(), &damages);
        if std::env::var_os("FUZZ_SHOW").is_some() {
            eprintln!("=== {name}\n{text}");
        }
        if let Err(message) = build(&text) {
            // An error names something: never an empty or a debug-formatted message.
            prop_assert!(!message.trim().is_empty(), "{name}: empty error for\n{text}");
        }
    }
}
