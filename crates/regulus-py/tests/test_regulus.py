"""regulus from Python: Gymnasium compliance, the native vector env, LQR, MDP solvers and
training, and regulus's Pendulum-v1 against Gymnasium's own."""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import regulus


def checker_warnings(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    return [str(w.message) for w in caught]


@pytest.mark.parametrize("env_id", [i for i in regulus.env_ids() if i not in ("Pendulum-v1", "CartPole-v1")])
def test_every_regulus_env_passes_gymnasium_check_env_without_warnings(env_id):
    assert checker_warnings(regulus.RegulusEnv(env_id)) == []


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_ports_warn_exactly_as_gymnasiums_own_envs(env_id):
    # The ports keep Gymnasium's spaces, so the checker says of them what it says of the originals.
    assert checker_warnings(regulus.RegulusEnv(env_id)) == checker_warnings(gym.make(env_id).unwrapped)


def test_gym_make_and_exact_initial_state():
    env = gym.make("regulus/cartpole-balance-v0")
    obs, info = env.reset(seed=3, options={"state": [0.0, 0.0, 0.1, 0.0]})
    assert obs.dtype == np.float32 and obs.shape == (5,)
    assert np.allclose(obs[2:4], [np.sin(0.1), np.cos(0.1)], atol=1e-7)
    obs, reward, terminated, truncated, info = env.step(np.array([0.0], dtype=np.float32))
    assert isinstance(reward, float) and not terminated and not truncated
    assert info["state"].shape == (4,)


def test_same_seed_same_episode():
    def run(seed):
        env = gym.make("regulus/furuta-balance-v0")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(20):
            obs, _, terminated, truncated, _ = env.step(np.array([0.3], dtype=np.float32))
            out.append(obs)
            if terminated or truncated:
                break
        return np.array(out)

    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_bad_input_raises_value_errors():
    with pytest.raises(ValueError, match="cartpole-balance"):
        regulus.RegulusEnv("cartpol")
    env = regulus.RegulusEnv("cartpole-balance")
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="x, x_dot, theta, theta_dot"):
        env.reset(options={"state": [1.0, 2.0]})
    with pytest.raises(ValueError, match="mas"):
        regulus.RegulusEnv("pendulum-balance", config="[plant]\nmas = 2.0")


def test_a_shielded_env_reports_its_corrections_in_info():
    env = regulus.RegulusEnv("cartpole-balance", config='shield = { kind = "lqr" }')
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.3, 0.0]})
    # Pushing the wrong way at 0.3 rad would leave the shield's set: it is corrected.
    _, _, terminated, _, info = env.step(np.array([-1.0], dtype=np.float32))
    assert info["shield"]["corrected"] and info["shield"]["magnitude"] > 0 and not terminated
    plain = regulus.RegulusEnv("cartpole-balance")
    plain.reset(seed=0)
    assert "shield" not in plain.step(np.array([0.0], dtype=np.float32))[4]
    with pytest.raises(ValueError, match="magic"):
        regulus.RegulusEnv("cartpole-balance", config='shield = { kind = "magic" }')


def test_pendulum_v1_matches_gymnasium():
    ours = gym.make("regulus/Pendulum-v1-v0")
    theirs = gym.make("Pendulum-v1")
    rng = np.random.default_rng(0)
    ours.reset(seed=0, options={"state": [2.0, -0.5]})
    theirs.reset(seed=0)
    theirs.unwrapped.state = np.array([2.0, -0.5])
    for _ in range(200):
        a = rng.uniform(-2, 2, size=(1,)).astype(np.float32)
        o1, r1, te1, tr1, _ = ours.step(a)
        o2, r2, te2, tr2, _ = theirs.step(a)
        assert np.allclose(o1, o2, atol=1e-5)
        assert abs(r1 - r2) < 1e-5
        assert (te1, tr1) == (te2, tr2)
    assert tr1


def test_native_vector_env_autoresets_in_the_same_step():
    venv = regulus.RegulusVectorEnv("CartPole-v1", 4)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, 4)
    ended = False
    for _ in range(200):
        obs, rewards, terminated, truncated, info = venv.step(np.ones(4, dtype=np.int64))
        if terminated.any():
            i = int(np.argmax(terminated))
            assert info["_final_obs"][i]
            assert abs(info["final_obs"][i][2]) > 0.2 and abs(obs[i][2]) <= 0.05
            ended = True
            break
    assert ended


def test_lqr_gain_is_the_thesis_gain():
    k = regulus.lqr("pendulum-balance", discrete=True, dt=0.025)
    assert k.shape == (1, 2)
    assert np.allclose(np.abs(k[0]), [19.3141, 6.2241], atol=1e-4)
    with pytest.raises(ValueError):
        regulus.lqr("CartPole-v1")


def test_solve_gridworld():
    values, policy = regulus.solve("gridworld", "vi")
    values_lp, _ = regulus.solve("gridworld", "lp")
    assert np.allclose(values, values_lp, atol=1e-8)
    assert max(values) == pytest.approx(1.0)


def test_solve_offers_the_cli_methods():
    # The same loader and methods as `regulus solve`: exact ones agree, the learners run with
    # their episode count and seed, the gridworld settings apply, and bad names are explained.
    exact, _ = regulus.solve("gridworld", "vi")
    pi, _ = regulus.solve("gridworld", "pi")
    assert np.allclose(exact, pi, atol=1e-8)
    learned, policy = regulus.solve("gridworld", "q-learning", iterations=3000, seed=1)
    again, _ = regulus.solve("gridworld", "q-learning", iterations=3000, seed=1)
    assert learned == again and len(learned) == len(exact) and len(policy) == len(exact)
    assert len(regulus.solve("gridworld", "sarsa", iterations=500)[0]) == len(exact)
    _, qac_policy = regulus.solve("gridworld", "qac", seed=3)
    _, vi_policy = regulus.solve("gridworld", "vi")
    assert sum(a == b for a, b in zip(qac_policy, vi_policy)) >= len(vi_policy) - 2
    costly, _ = regulus.solve("gridworld", "vi", living_reward=-0.5)
    assert sum(costly) < sum(exact)
    with pytest.raises(ValueError, match="q-learning"):
        regulus.solve("gridworld", "dp")
    with pytest.raises(ValueError, match="linear program"):
        regulus.solve("gridworld", "lp", iterations=3)


def test_train_load_and_predict(tmp_path):
    seen = []
    summary = regulus.train(
        "CartPole-v1", "dqn", str(tmp_path / "run"),
        config="[loop]\ntotal_steps = 3000\nlearning_starts = 500\neval_every = 0\n",
        callback=lambda m: seen.append(m["step"]),
    )
    assert summary["steps"] == 3000 and seen and seen == sorted(seen)
    policy = regulus.load(summary["run_dir"])
    action, state = policy.predict([0.0, 0.0, 0.01, 0.0])
    assert action.shape == () and int(action) in (0, 1) and state is None
    # A callback returning False stops the run.
    stopped = regulus.train("CartPole-v1", "dqn", str(tmp_path / "run2"),
                            config="[loop]\ntotal_steps = 3000\neval_every = 0\n", callback=lambda m: False)
    assert stopped["steps"] < 3000


@pytest.mark.parametrize("agent, section", [
    ("a2c", "[a2c]\nn_envs = 4\n"),
    ("reinforce", "[reinforce]\nbaseline = \"value\"\n"),
    ("qac", "[qac]\nsteps_per_row = 100\n"),
    ("ppo", "[ppo]\nn_steps = 256\n"),
])
def test_the_policy_gradient_agents_train_on_discrete_actions(tmp_path, agent, section):
    summary = regulus.train("CartPole-v1", agent, str(tmp_path / agent),
                            config=f"[loop]\ntotal_steps = 2000\neval_every = 0\n{section}")
    assert summary["steps"] >= 2000
    policy = regulus.load(summary["run_dir"])
    assert int(policy.predict([0.0, 0.0, 0.01, 0.0])[0]) in (0, 1)


def test_a_callbacks_exception_stops_the_run_and_is_raised(tmp_path):
    def boom(m):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        regulus.train("CartPole-v1", "dqn", str(tmp_path / "run"),
                      config="[loop]\ntotal_steps = 3000\neval_every = 0\n", callback=boom)
    # The run stopped at its first episode and wrote its checkpoint.
    assert (tmp_path / "run" / "checkpoint.bin").exists()


def test_ctrl_c_stops_training_with_a_checkpoint_and_raises_keyboard_interrupt(tmp_path):
    import _thread
    import signal
    import threading

    # A process started in the background by a non-interactive shell inherits SIGINT ignored,
    # and then interrupt_main does nothing: give SIGINT Python's handler for the test. The
    # budget is finite so that a broken stop fails the test instead of hanging it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            regulus.train("CartPole-v1", "dqn", str(tmp_path / "run"),
                          config="[loop]\ntotal_steps = 300000\neval_every = 0\n")
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert (tmp_path / "run" / "checkpoint.bin").exists()


def test_predict_refuses_non_finite_observations(tmp_path):
    summary = regulus.train("CartPole-v1", "dqn", str(tmp_path / "run"),
                            config="[loop]\ntotal_steps = 600\nlearning_starts = 100\neval_every = 0\n")
    policy = regulus.load(summary["run_dir"])
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite"):
            policy.predict([0.0, bad, 0.0, 0.0])


def test_stepping_after_the_episode_ended_warns_as_gymnasium_does():
    env = regulus._core.Env("CartPole-v1")
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _, _, shield = env.step(0)
        assert shield is None
    with pytest.warns(UserWarning, match="call reset"):
        env.step(0)
    env.reset(seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(0)


def test_kalman_gains_match_the_fixture_and_bad_covariances_are_explained():
    # tests/fixtures/kalman/kalman.json holds python-control's dlqe/lqe on the same inputs.
    import json
    import pathlib

    fixture = pathlib.Path(__file__).resolve().parents[3] / "tests" / "fixtures" / "kalman" / "kalman.json"
    cases = json.loads(fixture.read_text())["random"]
    for case in cases[:12]:
        args = [np.array(case[k]) for k in ("a", "g", "c", "qn", "rn")]
        if case["kind"] == "discrete":
            L, P, E, M, Z = regulus.dlqe(*args, filter_gains=True)
            assert np.allclose(M, case["m"], rtol=1e-8, atol=1e-12)
            assert np.allclose(Z, case["z"], rtol=1e-8, atol=1e-12)
            assert len(regulus.dlqe(*args)) == 3
        else:
            L, P, E = regulus.lqe(*args)
        assert np.allclose(L, case["l"], rtol=1e-8, atol=1e-12)
        assert np.allclose(P, case["p"], rtol=1e-8, atol=1e-12)
        assert E.dtype == complex and len(E) == len(case["a"])
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    with pytest.raises(ValueError, match="not detectable"):
        regulus.dlqe(a, np.eye(2), [[0.0, 1.0]], np.eye(2), [[0.01]])
    with pytest.raises(ValueError, match="Qn is not symmetric"):
        regulus.dlqe(a, np.eye(2), [[1.0, 0.0]], [[1.0, 0.5], [0.0, 1.0]], [[0.01]])
