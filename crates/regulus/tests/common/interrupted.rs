//! The bit-exact resume check of the on-policy agents: a run straight through, and the same
//! run interrupted and resumed from its last periodic checkpoint, must leave the same files.

// Every test binary compiles the whole common module; those that check no resume leave this
// unused.
#![allow(dead_code)]

use regulus::train::run::{self, TrainConfig};
use regulus::train::Progress;
use std::ops::ControlFlow;

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// Runs the TOML config `text` straight, and again stopped once `stop` steps are taken and
/// resumed, in scratch directories named after `name`; asserts the checkpoint and the logs
/// are byte-identical and returns the straight run's `updates.csv`.
pub fn assert_interrupted_run_resumes_exactly(name: &str, text: &str, stop: u64) -> String {
    let config = TrainConfig::from_toml(text).unwrap();
    let scratch = |side: &str| {
        let dir =
            std::env::temp_dir().join(format!("regulus-interrupted-{name}-{side}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    };
    let (a, b) = (scratch("straight"), scratch("split"));
    run::start(&config, &a, &mut quiet).unwrap();
    let summary = run::start(&config, &b, &mut |p: &Progress| {
        if p.step >= stop {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert!(summary.interrupted, "{name}: {summary:?}");
    run::resume(&b, None, &mut quiet).unwrap();
    for f in ["checkpoint.bin", "episodes.csv", "updates.csv", "evaluations.csv"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x.len() > 40, "{name}: {f} is nearly empty");
        assert!(x == y, "{name}: {f} differs after resume");
    }
    let updates = std::fs::read_to_string(a.join("updates.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
    updates
}
