//! Checkpoints can't be silently corrupted: thousands of random mutations of a valid
//! checkpoint of every agent (bit flips, truncations, insertions, deletions, appended bytes,
//! swapped sections) are each refused with an error or load to the very state that was saved;
//! none panics, and none makes the reader allocate beyond the file's own size. A second pass
//! re-seals each mutation with a valid checksum, so that the section parsers below the
//! checksum meet the damage too: they must refuse it or load it, never panic.

mod common;

use common::counting_alloc::take_largest;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use regulus::train::checkpoint;
use regulus::train::run::{self, Learner, TrainConfig};
use regulus::train::Progress;
use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("regulus-integrity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A small run of `agent`, long enough that its checkpoint holds trained networks, optimizer
/// state and (off-policy) a partly filled replay buffer.
fn tiny(agent: &str) -> TrainConfig {
    let (env, section) = match agent {
        "dqn" => ("CartPole-v1", "[dqn]\nhidden = [8]\nbatch_size = 16\n".to_string()),
        "a2c" => ("CartPole-v1", "[a2c]\nhidden = [8]\nn_envs = 2\nn_steps = 8\n".to_string()),
        "qac" => ("CartPole-v1", "[qac]\nhidden = [8]\ncritic_hidden = []\nsteps_per_row = 7\n".to_string()),
        "reinforce" => (
            "CartPole-v1",
            "[reinforce]\nhidden = [8]\nepisodes_per_update = 2\nbaseline = \"value\"\n".to_string(),
        ),
        "ppo" => (
            "Pendulum-v1",
            "[ppo]\nhidden = [8]\nn_envs = 2\nn_steps = 64\nbatch_size = 32\nn_epochs = 1\n".to_string(),
        ),
        other => {
            let section = if other == "ddpg-per" { "ddpg" } else { other };
            ("Pendulum-v1", format!("[{section}]\nhidden = [8]\nbatch_size = 16\n"))
        }
    };
    let text = format!(
        "env = \"{env}\"\nagent = \"{agent}\"\nseed = 3\n[loop]\ntotal_steps = 300\nlearning_starts = 100\n\
         buffer_size = 1000\neval_every = 0\ncheckpoint_every = 1000\n{section}"
    );
    TrainConfig::from_toml(&text).unwrap()
}

/// Decodes `bytes` into a fresh learner of `config` and encodes what it restored.
fn round_trip(config: &TrainConfig, bytes: &[u8]) -> Result<Vec<u8>, String> {
    let env = config.make_env().unwrap();
    let mut learner = config.make_learner(env.as_ref()).unwrap();
    let off_policy = matches!(learner, Learner::OffPolicy(_));
    let restored = checkpoint::decode(bytes, learner.agent_mut(), off_policy)?;
    Ok(checkpoint::encode(learner.agent(), restored.replay.as_deref(), &restored.state).unwrap())
}

/// The byte ranges of the three sections (length prefix included) of a valid checkpoint.
fn sections(bytes: &[u8]) -> Vec<std::ops::Range<usize>> {
    let mut at = 12;
    (0..3)
        .map(|_| {
            let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
            let range = at..at + 8 + len;
            at = range.end;
            range
        })
        .collect()
}

/// One random mutation of `valid`, and its name for the failure message.
fn mutate(valid: &[u8], rng: &mut Pcg64Mcg) -> (Vec<u8>, String) {
    let mut b = valid.to_vec();
    let n = b.len();
    let kind = rng.random_range(0..6);
    let name = match kind {
        0 => {
            let flips = rng.random_range(1..=3);
            for _ in 0..flips {
                let i = rng.random_range(0..n);
                b[i] ^= 1 << rng.random_range(0..8);
            }
            format!("{flips} bit flips")
        }
        1 => {
            let keep = rng.random_range(0..n);
            b.truncate(keep);
            format!("truncated to {keep} bytes")
        }
        2 => {
            let at = rng.random_range(0..=n);
            let extra: Vec<u8> = (0..rng.random_range(1..64)).map(|_| rng.random()).collect();
            b.splice(at..at, extra.iter().copied());
            format!("{} bytes inserted at {at}", extra.len())
        }
        3 => {
            let at = rng.random_range(0..n);
            let len = rng.random_range(1..=(n - at).min(64));
            b.drain(at..at + len);
            format!("{len} bytes deleted at {at}")
        }
        4 => {
            let extra: Vec<u8> = (0..rng.random_range(1..16)).map(|_| rng.random()).collect();
            b.extend_from_slice(&extra);
            format!("{} bytes appended", extra.len())
        }
        _ => {
            let s = sections(valid);
            let (i, j) = match rng.random_range(0..3) {
                0 => (0, 1),
                1 => (1, 2),
                _ => (0, 2),
            };
            let mut out = valid[..12].to_vec();
            let order: Vec<usize> = (0..3)
                .map(|k| {
                    if k == i {
                        j
                    } else if k == j {
                        i
                    } else {
                        k
                    }
                })
                .collect();
            for k in order {
                out.extend_from_slice(&valid[s[k].clone()]);
            }
            out.extend_from_slice(&valid[s[2].end..]);
            b = out;
            format!("sections {i} and {j} swapped")
        }
    };
    (b, name)
}

/// `bytes` with its last four bytes replaced by the CRC-32C of the rest, as a file written
/// by a careless tool (rather than damaged) would be.
fn resealed(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 16 {
        let body = bytes.len() - 4;
        let crc = crc32c(&bytes[..body]);
        bytes[body..].copy_from_slice(&crc.to_le_bytes());
    }
    bytes
}

/// CRC-32C (Castagnoli, reflected, polynomial 0x82F63B78) bit by bit: an independent check of
/// the checksum the library writes.
fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc ^= byte as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0x82F6_3B78 } else { crc >> 1 };
        }
    }
    !crc
}

const AGENTS: [&str; 9] = ["dqn", "ddpg", "ddpg-per", "td3", "sac", "ppo", "a2c", "reinforce", "qac"];

#[test]
fn every_agents_checkpoint_round_trips_and_ends_with_its_crc32c() {
    for agent in AGENTS {
        let dir = scratch(&format!("valid-{agent}"));
        let config = tiny(agent);
        run::start(&config, &dir, &mut quiet).unwrap();
        let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
        let body = bytes.len() - 4;
        assert_eq!(bytes[body..], crc32c(&bytes[..body]).to_le_bytes(), "{agent}");
        assert_eq!(round_trip(&config, &bytes).unwrap(), bytes, "{agent}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn random_mutations_are_refused_or_change_nothing() {
    const CASES: usize = 1000;
    for (a, agent) in AGENTS.iter().enumerate() {
        let dir = scratch(&format!("mutations-{agent}"));
        let config = tiny(agent);
        run::start(&config, &dir, &mut quiet).unwrap();
        let valid = std::fs::read(dir.join("checkpoint.bin")).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(1000 + a as u64);
        let (mut changed, mut refused, mut resealed_refused, mut resealed_loaded) = (0, 0, 0, 0);
        for case in 0..CASES {
            let (bytes, what) = mutate(&valid, &mut rng);
            changed += usize::from(bytes != valid);
            take_largest();
            let outcome = catch_unwind(AssertUnwindSafe(|| round_trip(&config, &bytes)));
            let largest = take_largest();
            match outcome {
                Err(_) => panic!("{agent} case {case} ({what}) panicked"),
                Ok(Ok(out)) => {
                    assert_eq!(out, valid, "{agent} case {case} ({what}) loaded a different state")
                }
                Ok(Err(_)) => refused += 1,
            }
            // Everything refused by the checksum is refused before it is parsed: nothing is
            // allocated beyond the agent built from the config and a copy of the file.
            assert!(largest <= 4 * valid.len() + (1 << 20), "{agent} case {case} ({what}): {largest} bytes");

            let bytes = resealed(bytes);
            match catch_unwind(AssertUnwindSafe(|| round_trip(&config, &bytes))) {
                Err(_) => panic!("{agent} case {case} ({what}, resealed) panicked"),
                Ok(Ok(_)) => resealed_loaded += 1,
                Ok(Err(_)) => resealed_refused += 1,
            }
        }
        eprintln!(
            "{agent}: {CASES} mutations, {changed} changing the file, {refused} refused; resealed: \
             {resealed_refused} refused, {resealed_loaded} loaded"
        );
        // Every mutation that changed a byte is refused (one that changed nothing loads the
        // saved state, checked above).
        assert_eq!(refused, changed, "{agent}: {refused} of {changed} changed files refused");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_changed_step_in_the_header_is_refused_and_the_logs_are_kept() {
    let dir = scratch("header-step");
    run::start(&tiny("td3"), &dir, &mut quiet).unwrap();
    let ckpt = dir.join("checkpoint.bin");
    let valid = std::fs::read(&ckpt).unwrap();
    let episodes = std::fs::read(dir.join("episodes.csv")).unwrap();
    // The header is JSON: rewrite its step as a resume would read it.
    let text = String::from_utf8_lossy(&valid).into_owned();
    let at = text.find("\"step\":300").expect("the header names its step");
    let mut bytes = valid.clone();
    bytes[at + 8..at + 11].copy_from_slice(b"100");
    std::fs::write(&ckpt, &bytes).unwrap();
    let err = run::resume(&dir, Some(600), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("checksum"), "{err}");
    assert_eq!(std::fs::read(dir.join("episodes.csv")).unwrap(), episodes, "rows were deleted");
    // Bytes appended after the checksum are refused too.
    let mut appended = valid.clone();
    appended.extend_from_slice(b"garbage");
    std::fs::write(&ckpt, &appended).unwrap();
    let err = run::resume(&dir, Some(600), &mut quiet).unwrap_err().to_string();
    assert!(err.contains("checksum") || err.contains("follow"), "{err}");
    // The intact file resumes.
    std::fs::write(&ckpt, &valid).unwrap();
    assert_eq!(run::resume(&dir, Some(600), &mut quiet).unwrap().steps, 600);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_loop_state_round_trips_every_float_bit_for_bit() {
    // The update window a checkpoint carries is JSON; a last bit lost in parsing changed a
    // resumed run's updates.csv (a grad_norm of 4.82808869035999 read back as …991).
    let config = tiny("td3");
    let env = config.make_env().unwrap();
    let learner = config.make_learner(env.as_ref()).unwrap();
    let replay = config.replay.build(1000, 3, 1).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(8);
    let mut state = regulus::train::LoopState::new(3);
    let mut value = |k: u64| -> f64 {
        let mantissa: f64 = rng.random::<f64>() * 10.0;
        if k == 0 {
            4.82808869035999
        } else {
            mantissa * 10f64.powi(rng.random_range(-30..30))
        }
    };
    for k in 0..2000 {
        state.pending_updates.push(regulus::train::metrics::UpdateRecord {
            step: k,
            updates: k,
            loss: value(k),
            actor_loss: value(k + 1),
            mean_q: -value(k + 1),
            grad_norm: value(k),
            mean_q2: Some(value(k + 1)),
        });
    }
    state.last_eval = Some(-value(1));
    let bytes = checkpoint::encode(learner.agent(), Some(replay.as_ref()), &state).unwrap();
    let mut fresh = config.make_learner(env.as_ref()).unwrap();
    let restored = checkpoint::decode(&bytes, fresh.agent_mut(), true).unwrap();
    assert_eq!(restored.state.last_eval.map(f64::to_bits), state.last_eval.map(f64::to_bits));
    for (a, b) in restored.state.pending_updates.iter().zip(&state.pending_updates) {
        let bits = |r: &regulus::train::metrics::UpdateRecord| {
            [r.loss, r.actor_loss, r.mean_q, r.grad_norm, r.mean_q2.unwrap()].map(f64::to_bits)
        };
        assert_eq!(bits(a), bits(b), "update {}", b.updates);
    }
    assert_eq!(restored.state.pending_updates.len(), state.pending_updates.len());
}
