"""Stable-Baselines3 on regulus: PPO and TD3 on ``gymnasium.make`` envs, the SB3 adapter of the
native vector env (``regulus.sb3.RegulusSb3VecEnv``) against SB3's own ``DummyVecEnv``, and SB3's
env checker.

Skipped when Stable-Baselines3 is not installed, except where REGULUS_REQUIRE_SB3=1 (as
``.ci/run`` sets): there a missing SB3 fails the run instead of skipping these tests.
"""
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import regulus

if os.environ.get("REGULUS_REQUIRE_SB3") == "1":
    import stable_baselines3  # noqa: F401  (CI: a missing SB3 is an error, not a skip)
else:
    pytest.importorskip("stable_baselines3")

import torch  # noqa: E402
from stable_baselines3 import PPO, TD3  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor  # noqa: E402

from regulus.sb3 import RegulusSb3VecEnv  # noqa: E402

SMALL_NET = dict(net_arch=[32, 32])


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Two cores, shared: one thread is faster here than torch's default and keeps runs steady.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


class Recorder(BaseCallback):
    """Counts the env steps SB3 takes and keeps what it saw of rewards and observations."""

    def __init__(self):
        super().__init__()
        self.steps = 0
        self.finite = True
        self.dones = 0

    def _on_step(self) -> bool:
        self.steps += 1
        self.finite &= bool(np.isfinite(self.locals["new_obs"]).all() and np.isfinite(self.locals["rewards"]).all())
        self.dones += int(np.sum(self.locals["dones"]))
        return True


def params_finite(model):
    return all(torch.isfinite(p).all() for p in model.policy.parameters())


def assert_predicts_in_space(model, env, obs):
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == env.action_space.shape
    assert env.action_space.contains(action), action


# -- PPO and TD3 on gymnasium.make envs --------------------------------------------------


def test_ppo_trains_on_a_gym_make_env():
    env = gym.make("regulus/pendulum-balance-v0")
    recorder = Recorder()
    model = PPO("MlpPolicy", env, n_steps=512, batch_size=128, n_epochs=2, policy_kwargs=SMALL_NET,
                seed=0, device="cpu")
    model.learn(total_timesteps=2048, callback=recorder)
    assert model.num_timesteps == 2048 and recorder.steps == 2048
    assert recorder.finite and params_finite(model)
    # SB3 wrapped the env in its Monitor: whole episodes, at most the 100-step horizon long.
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 2048 // 100 and all(1 <= e["l"] <= 100 and np.isfinite(e["r"]) for e in episodes)
    obs, _ = env.reset(seed=1)
    assert_predicts_in_space(model, env, obs)


def test_td3_trains_on_a_gym_make_env_and_stores_time_limits_as_timeouts():
    env = gym.make("regulus/Pendulum-v1-v0")  # never terminates, truncated at 200 steps
    model = TD3("MlpPolicy", env, learning_starts=200, batch_size=64, buffer_size=5000,
                policy_kwargs=SMALL_NET, seed=0, device="cpu")
    model.learn(total_timesteps=1000)
    assert model.num_timesteps == 1000 and model.replay_buffer.size() == 1000
    buffer = model.replay_buffer
    ends = np.flatnonzero(buffer.dones[:1000, 0])
    # Episode ends are time limits, stored as timeouts (so TD3 bootstraps through them).
    assert ends.tolist() == [199, 399, 599, 799, 999]
    assert buffer.timeouts[:1000, 0].tolist() == buffer.dones[:1000, 0].tolist()
    assert np.isfinite(buffer.rewards[:1000]).all() and params_finite(model)
    obs, _ = env.reset(seed=1)
    assert_predicts_in_space(model, env, obs)


# -- the SB3 adapter of the native vector env ----------------------------------------------


def dummy(env_id, n):
    return DummyVecEnv([lambda: gym.make(f"regulus/{env_id}-v0") for _ in range(n)])


def random_actions(space, n, steps, seed):
    space.seed(seed)
    return [np.stack([space.sample() for _ in range(n)]) for _ in range(steps)]


@pytest.mark.parametrize("env_id, steps", [("Pendulum-v1", 450), ("CartPole-v1", 300), ("pendulum-balance", 250)])
def test_adapter_steps_exactly_as_dummy_vec_env(env_id, steps):
    # Same seeds, same actions: the same observations, rewards, dones and end-of-episode infos
    # as SB3's DummyVecEnv stepping the Gymnasium-wrapped single envs, autoresets included.
    n = 4
    ours, theirs = RegulusSb3VecEnv(env_id, n), dummy(env_id, n)
    assert isinstance(ours, VecEnv) and ours.num_envs == n
    assert ours.observation_space == theirs.observation_space and ours.action_space == theirs.action_space
    ours.seed(7)
    theirs.seed(7)
    assert np.array_equal(ours.reset(), theirs.reset())
    ended = timeouts = 0
    for actions in random_actions(ours.action_space, n, steps, seed=3):
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        assert o1.shape == (n, *ours.observation_space.shape) and o1.dtype == np.float32
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert r1.dtype == r2.dtype and d1.dtype == np.bool_
        for a, b in zip(i1, i2):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in a:
                assert np.array_equal(a["terminal_observation"], b["terminal_observation"])
                ended += 1
                timeouts += a["TimeLimit.truncated"]
    assert ended > 0
    if env_id == "Pendulum-v1":
        assert ended == timeouts == 2 * n  # time limits at steps 200 and 400 in every copy
    if env_id == "CartPole-v1":
        assert timeouts < ended  # random actions topple the pole: terminations, not time limits


def test_adapter_seeding():
    def first_obs(seed=None, resets=1):
        venv = RegulusSb3VecEnv("cartpole-balance", 3)
        if seed is not None:
            venv.seed(seed)
        for _ in range(resets):
            obs = venv.reset()
        return obs

    assert np.array_equal(first_obs(5), first_obs(5))
    assert not np.array_equal(first_obs(5), first_obs(6))
    obs = first_obs(5)
    assert len({tuple(row) for row in obs}) == 3  # copy i is seeded with 5 + i
    # Seeds are used once; later resets continue each copy's generator.
    assert not np.array_equal(first_obs(5, resets=2), first_obs(5))
    # Unseeded, every new vector env starts somewhere else (a never-seeded native env would
    # start each copy as if seeded with 0).
    assert not np.array_equal(first_obs(), first_obs())


def test_adapter_attributes_and_unsupported_calls():
    venv = RegulusSb3VecEnv("furuta-balance", 2)
    assert venv.get_attr("render_mode") == [None, None]
    assert venv.get_attr("action_space", indices=1) == [venv.action_space]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False]
    assert venv.has_attr("observation_space") and not venv.has_attr("state")
    with pytest.raises(AttributeError, match="run in Rust"):
        venv.get_attr("state")
    with pytest.raises(AttributeError):
        venv.env_method("reset")
    venv.set_options({"state": [0.0] * 6})
    with pytest.raises(ValueError, match="reset options"):
        venv.reset()
    venv.reset()  # the rejected options are dropped
    with pytest.raises(ValueError):
        venv.step(np.full((2, 1), np.nan, dtype=np.float32))
    # An existing RegulusVectorEnv can be wrapped too.
    wrapped = RegulusSb3VecEnv(regulus.RegulusVectorEnv("CartPole-v1", 3))
    assert wrapped.num_envs == 3 and wrapped.reset().shape == (3, 4)


@pytest.mark.parametrize("env_id", ["pendulum-balance", "CartPole-v1"])
def test_ppo_trains_on_the_native_vector_env(env_id):
    n = 8
    venv = VecMonitor(RegulusSb3VecEnv(env_id, n))
    recorder = Recorder()
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, policy_kwargs=SMALL_NET,
                seed=0, device="cpu")
    model.learn(total_timesteps=4096, callback=recorder)
    assert model.num_timesteps == 4096 and recorder.steps == 4096 // n
    assert recorder.finite and params_finite(model)
    horizon = {"pendulum-balance": 100, "CartPole-v1": 500}[env_id]
    episodes = list(model.ep_info_buffer)
    assert len(episodes) == min(recorder.dones, 100) > 0
    assert all(1 <= e["l"] <= horizon and np.isfinite(e["r"]) for e in episodes)
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (n, *venv.action_space.shape)
    assert all(venv.action_space.contains(a) for a in actions)


def test_td3_on_the_native_vector_env_bootstraps_through_time_limits():
    n = 2
    venv = RegulusSb3VecEnv("Pendulum-v1", n)
    model = TD3("MlpPolicy", venv, learning_starts=200, batch_size=64, buffer_size=2000,
                policy_kwargs=SMALL_NET, seed=0, device="cpu")
    model.learn(total_timesteps=1200)
    buffer = model.replay_buffer
    assert model.num_timesteps == 1200 and buffer.size() == 600  # one row holds both copies
    # Every copy ends its episode on the 200-step time limit: rows 199 and 399, stored as
    # timeouts, with the terminal observation (not the next episode's first) as next obs.
    assert np.flatnonzero(buffer.dones[:600].any(axis=1)).tolist() == [199, 399, 599]
    assert buffer.dones[:600].sum() == 3 * n and (buffer.timeouts[:600] == buffer.dones[:600]).all()
    next_after_end = buffer.next_observations[199]
    first_of_next = buffer.observations[200]
    assert not np.allclose(next_after_end, first_of_next)
    assert np.isfinite(buffer.rewards[:600]).all() and params_finite(model)
    actions, _ = model.predict(venv.reset(), deterministic=True)
    assert actions.shape == (n, 1) and all(venv.action_space.contains(a) for a in actions)


# -- SB3's env checker and the import guard ------------------------------------------------


def sb3_checker_warnings(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    return sorted(str(w.message) for w in caught)


@pytest.mark.parametrize("env_id", regulus.env_ids())
def test_sb3_check_env(env_id):
    ours = sb3_checker_warnings(gym.make(f"regulus/{env_id}-v0"))
    if env_id in ("Pendulum-v1", "CartPole-v1"):
        # The ports say to SB3's checker what Gymnasium's own envs say.
        assert ours == sb3_checker_warnings(gym.make(env_id))
    else:
        assert ours == []


def test_adapter_module_imports_without_sb3_and_says_what_is_missing():
    code = (
        "import sys; sys.modules['stable_baselines3'] = None\n"
        "from regulus.sb3 import RegulusSb3VecEnv\n"
        "try:\n"
        "    RegulusSb3VecEnv('CartPole-v1', 2)\n"
        "except ImportError as e:\n"
        "    print('ImportError:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.startswith("ImportError:") and "pip install stable-baselines3" in out
