"""`regulus export`, checked rather than trusted: 1,000 random observations (and states)
through the Rust policy, the ONNX file under onnxruntime and the compiled C agree to 1e-5 in
physical units (discrete actions exactly), and the compiled C hybrid drives the Rust plant
along the Rust hybrid's trajectory."""
import ctypes
import shutil
import subprocess

import numpy as np
import onnxruntime as ort
import pytest

import regulus

N = 1000
TOLERANCE = 1e-5  # physical units (N·m, N)


def _train(tmp_path_factory, env_id, agent, section, extra=""):
    out = tmp_path_factory.mktemp(f"{env_id}-{agent}") / "run"
    config = (
        f"seed = 1\n[loop]\ntotal_steps = 1500\nlearning_starts = 300\nbuffer_size = 5000\n"
        f"eval_every = 0\ncheckpoint_every = 0\n{extra}\n{section}"
    )
    regulus.train(env_id, agent, str(out), config=config)
    return str(out)


RUNS = {
    "td3": ("pendulum-swingup", "td3", "[td3]\nhidden = [32, 32]\nbatch_size = 64\n", ""),
    # Layer normalization and observation statistics go through the graph too.
    "td3-normalized": (
        "pendulum-balance", "td3", "[td3]\nhidden = [32, 32]\nbatch_size = 64\nlayer_norm = true\n",
        "normalize_observations = true\n",
    ),
    "sac": ("pendulum-swingup", "sac", "[sac]\nhidden = [32, 32]\nbatch_size = 64\n", ""),
    "ppo": (
        "pendulum-swingup", "ppo",
        "[ppo]\nhidden = [32, 32]\nn_envs = 2\nn_steps = 128\nbatch_size = 64\nn_epochs = 2\nnormalize_observations = true\n",
        "",
    ),
    "dqn": ("CartPole-v1", "dqn", "[dqn]\nhidden = [32, 32]\nbatch_size = 64\ndueling = true\n", ""),
    # The robot's actions are m/s and rad/s on ranges not centred on 0; its lidar observation
    # is no function of a plant state.
    "td3-robot": ("robot-nav", "td3", "[td3]\nhidden = [32, 32]\nbatch_size = 64\n", ""),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return {name: _train(tmp_path_factory, *spec) for name, spec in RUNS.items()}


def _compile(c_file, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "the C check needs a C compiler (cc) on PATH"
    lib = tmp_path / "libpolicy.so"
    subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC",
         str(c_file), "-o", str(lib), "-lm"],
        check=True, capture_output=True, text=True,
    )
    return ctypes.CDLL(str(lib))


def _c_act(lib, fn, inputs, act_dim):
    f = getattr(lib, fn)
    f.argtypes = [ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_float)]
    out = np.zeros((len(inputs), act_dim), dtype=np.float32)
    for i, x in enumerate(inputs):
        x = np.ascontiguousarray(x, dtype=np.float32)
        o = np.zeros(act_dim, dtype=np.float32)
        f(x.ctypes.data_as(ctypes.POINTER(ctypes.c_float)), o.ctypes.data_as(ctypes.POINTER(ctypes.c_float)))
        out[i] = o
    return out.astype(np.float64)


def _physical(info, a):
    a = np.clip(np.asarray(a, dtype=np.float64), info["action_low"], info["action_high"])
    return a * np.asarray(info["action_scale"]) + np.asarray(info["action_offset"])


def _check(run, tmp_path, hybrid=False):
    rng = np.random.default_rng(7)
    onnx_info = regulus.export(run, "onnx", str(tmp_path / "policy.onnx"), hybrid=hybrid)
    info = regulus.export(run, "c", str(tmp_path / "policy"), hybrid=hybrid)
    assert info["files"] == [str(tmp_path / "policy.h"), str(tmp_path / "policy.c")]
    assert onnx_info["metadata"]["regulus.version"] == info["metadata"]["regulus.version"]
    policy = regulus.load(run, hybrid=hybrid)
    obs = rng.uniform(-1.5, 1.5, size=(N, info["obs_dim"])).astype(np.float32)
    states = rng.uniform(-4.0, 4.0, size=(N, info["state_dim"])).astype(np.float32)

    session = ort.InferenceSession(str(tmp_path / "policy.onnx"), providers=["CPUExecutionProvider"])
    meta = session.get_modelmeta().custom_metadata_map
    assert meta["regulus.env_id"] == policy.env_id
    onnx_out = session.run(None, {"obs": obs})
    lib = _compile(tmp_path / "policy.c", tmp_path)

    if info["discrete"]:
        rust, _ = policy.predict(obs)
        assert onnx_out[0].dtype == np.int64 and onnx_out[0].shape == (N,)
        assert (onnx_out[0] == rust).all()
        assert onnx_out[1].shape == (N, info["discrete"])
        assert (_c_act(lib, "regulus_policy_act", obs, 1)[:, 0] == rust).all()
        return
    rust = _physical(info, policy.predict(obs)[0].astype(np.float64))
    assert onnx_out[0].shape == (N, info["act_dim"])
    assert np.abs(onnx_out[0] - rust).max() <= TOLERANCE
    assert np.abs(_c_act(lib, "regulus_policy_act", obs, info["act_dim"]) - rust).max() <= TOLERANCE
    # Through the env's own observation transform, from raw states.
    if not info["has_state"]:
        assert policy.env_id == "robot-nav"
        assert "regulus_policy_act_state" not in (tmp_path / "policy.h").read_text()
        return
    rust = np.array([_physical(info, policy.predict_state(s.astype(np.float64))) for s in states])
    c = _c_act(lib, "regulus_policy_act_state", states, info["act_dim"])
    assert np.abs(c - rust).max() <= TOLERANCE


@pytest.mark.parametrize("name", list(RUNS))
def test_onnx_and_c_act_as_the_rust_policy(runs, name, tmp_path):
    _check(runs[name], tmp_path)


def test_the_hybrid_exports_as_the_rust_hybrid(runs, tmp_path):
    _check(runs["td3"], tmp_path, hybrid=True)


def test_the_compiled_c_hybrid_drives_the_plant_along_the_rust_hybrids_trajectory(runs, tmp_path):
    run = runs["td3"]
    info = regulus.export(run, "c", str(tmp_path / "hybrid"), hybrid=True)
    lib = _compile(tmp_path / "hybrid.c", tmp_path)
    policy = regulus.load(run, hybrid=True)
    trajectories = []
    for controller in ("rust", "c"):
        env = regulus.RegulusEnv("pendulum-swingup")
        env.reset(seed=3)
        states = [env._env.state()]
        for _ in range(400):
            state = np.asarray(states[-1])
            if controller == "rust":
                action = np.asarray(policy.predict_state(state), dtype=np.float64)
            else:
                physical = _c_act(lib, "regulus_policy_act_state", [state], info["act_dim"])[0]
                action = (physical - np.asarray(info["action_offset"])) / np.asarray(info["action_scale"])
            _, _, terminated, truncated, _ = env.step(action.astype(np.float32))
            states.append(env._env.state())
            if terminated or truncated:
                break
        trajectories.append(np.array(states))
    rust, c = trajectories
    assert rust.shape == c.shape and len(rust) > 100
    assert np.abs(rust - c).max() <= 1e-4


def test_bad_requests_are_explained(runs, tmp_path):
    with pytest.raises(ValueError, match="unknown export format"):
        regulus.export(runs["td3"], "tflite", str(tmp_path / "p"))
    regulus.export(runs["td3"], "onnx", str(tmp_path / "p.onnx"))
    with pytest.raises(ValueError, match="already exists"):
        regulus.export(runs["td3"], "onnx", str(tmp_path / "p.onnx"))
    regulus.export(runs["td3"], "onnx", str(tmp_path / "p.onnx"), force=True)
    with pytest.raises(ValueError, match="discrete"):
        regulus.export(runs["dqn"], "c", str(tmp_path / "q"), hybrid=True)
