//! `regulus export` as a user runs it: the files it writes, the baseline LQR without a run,
//! and what it refuses.

mod common;

use common::{regulus, stderr, stdout, temp_dir, train_tiny};

#[test]
fn export_writes_onnx_and_c_and_keeps_what_exists() {
    let dir = temp_dir("export");
    let run = dir.join("run");
    train_tiny("pendulum-swingup", "td3", &run);
    let onnx = dir.join("policy.onnx");
    let o = regulus(&[
        "export",
        "--run",
        run.to_str().unwrap(),
        "--format",
        "onnx",
        "--out",
        onnx.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("torque [N·m]"), "{}", stdout(&o));
    let bytes = std::fs::read(&onnx).unwrap();
    // ModelProto field 1 (ir_version) = 7 comes first; the metadata names the env.
    assert_eq!(&bytes[..2], &[0x08, 0x07]);
    assert!(bytes.windows(16).any(|w| w == b"pendulum-swingup"));

    // C: PATH.h and PATH.c, whatever extension --out has, with the documented API.
    let o = regulus(&[
        "export",
        "--run",
        run.to_str().unwrap(),
        "--format",
        "c",
        "--hybrid",
        "--out",
        dir.join("ctrl.c").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let header = std::fs::read_to_string(dir.join("ctrl.h")).unwrap();
    for line in [
        "#define REGULUS_POLICY_OBS_DIM 3",
        "#define REGULUS_POLICY_STATE_DIM 2",
        "#define REGULUS_POLICY_ACT_DIM 1",
        "void regulus_policy_act(const float *obs, float *action);",
        "void regulus_policy_act_state(const float *state, float *action);",
    ] {
        assert!(header.contains(line), "{line} missing from\n{header}");
    }
    let source = std::fs::read_to_string(dir.join("ctrl.c")).unwrap();
    assert!(!source.contains("malloc(") && !source.contains("<stdio.h>") && source.contains("expf("));

    // An existing file is kept unless --force.
    let o = regulus(&[
        "export",
        "--run",
        run.to_str().unwrap(),
        "--format",
        "onnx",
        "--out",
        onnx.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("already exists") && stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&onnx).unwrap(), bytes);
    let o = regulus(&[
        "export",
        "--run",
        run.to_str().unwrap(),
        "--format",
        "onnx",
        "--out",
        onnx.to_str().unwrap(),
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_lqr_exports_without_a_run_and_bad_requests_say_what_to_do() {
    let dir = temp_dir("export-lqr");
    let out = dir.join("lqr");
    let o = regulus(&[
        "export",
        "--policy",
        "lqr",
        "--env",
        "cartpole-balance",
        "--discrete",
        "--format",
        "c",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("LQR (discrete"), "{}", stdout(&o));
    assert!(std::fs::read_to_string(dir.join("lqr.c")).unwrap().contains("lqr_k"));

    let o = regulus(&["export", "--format", "onnx", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--run DIR"), "{}", stderr(&o));
    let o = regulus(&["export", "--policy", "lqr", "--format", "onnx", "--out", out.to_str().unwrap()]);
    assert!(stderr(&o).contains("--env"), "{}", stderr(&o));
    let o = regulus(&[
        "export",
        "--policy",
        "lqr",
        "--env",
        "CartPole-v1",
        "--format",
        "onnx",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("discrete actions"), "{}", stderr(&o));
    let o =
        regulus(&["export", "--run", dir.join("nothing").to_str().unwrap(), "--format", "c", "--out", "x"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("regulus train"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
