//! The same run on every instruction set this processor has (`REGULUS_ISA`): the products'
//! kernels are each element's chain of fused multiply-adds in one order, so a training's
//! checkpoint and logs are the same bytes on the portable loops, AVX2 and AVX-512.

mod common;

use common::{stderr, temp_dir};
use regulus::nn::Isa;
use std::path::Path;
use std::process::Command;

fn train(isa: Isa, args: &[&str], out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_regulus"))
        .env("REGULUS_ISA", isa.name())
        .args(["train", "--quiet", "--set", "loop.tensorboard=false", "--out", out.to_str().unwrap()])
        .args(args)
        .output()
        .expect("run regulus");
    assert!(o.status.success(), "{isa}: {}", stderr(&o));
}

fn same_files_on_every_isa(name: &str, args: &[&str]) {
    let dir = temp_dir(name);
    let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|isa| isa.available()).collect();
    for &isa in &isas {
        train(isa, args, &dir.join(isa.name()));
    }
    for file in ["checkpoint.bin", "updates.csv", "episodes.csv", "evaluations.csv"] {
        let want = std::fs::read(dir.join("portable").join(file)).unwrap();
        for isa in &isas[1..] {
            let got = std::fs::read(dir.join(isa.name()).join(file)).unwrap();
            assert!(got == want, "{name}: {file} differs between portable and {isa}");
        }
    }
}

#[test]
fn td3_relu_networks_give_the_same_bytes_on_every_instruction_set() {
    same_files_on_every_isa(
        "isa-td3",
        &[
            "--env",
            "Pendulum-v1",
            "--agent",
            "td3",
            "--steps",
            "500",
            "--set",
            "loop.learning_starts=200",
            "--set",
            "loop.eval_every=250",
            "--set",
            "td3.hidden=[70, 40]",
        ],
    );
}

#[test]
fn ppo_tanh_networks_give_the_same_bytes_on_every_instruction_set() {
    same_files_on_every_isa(
        "isa-ppo",
        &["--env", "CartPole-v1", "--agent", "ppo", "--steps", "1024", "--set", "loop.eval_every=512"],
    );
}

#[test]
fn a_bad_setting_is_named_before_any_work() {
    let o = Command::new(env!("CARGO_BIN_EXE_regulus"))
        .env("REGULUS_ISA", "sse9")
        .args(["envs"])
        .output()
        .expect("run regulus");
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("REGULUS_ISA") && err.contains("portable, avx2, avx512"), "{err}");
}
