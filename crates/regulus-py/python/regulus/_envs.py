"""Every regulus env as a Gymnasium env, the native vector env, and their registration."""
from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv as _GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _core


_GYMNASIUM_PORTS = ("Pendulum-v1", "CartPole-v1")


def _space(desc, env_id: str = "") -> spaces.Space:
    if desc[0] == "discrete":
        return spaces.Discrete(int(desc[1]))
    low = np.asarray(desc[1], dtype=np.float32)
    high = np.asarray(desc[2], dtype=np.float32)
    if env_id not in _GYMNASIUM_PORTS:
        # Unbounded coordinates (velocities, cart position) are written as the largest float32
        # rather than ±inf, which Gymnasium's checker flags; the ports keep Gymnasium's exact
        # spaces, infinities included.
        big = np.finfo(np.float32).max
        low = np.where(np.isinf(low), -big, low).astype(np.float32)
        high = np.where(np.isinf(high), big, high).astype(np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


class RegulusEnv(gym.Env):
    """A regulus env with Gymnasium's API.

    ``reset(options={"state": [...]})`` starts from an exact plant state. Observations are
    float32, like Gymnasium's classic-control envs; ``info["state"]`` is the raw plant state.

    Parameters
    ----------
    env_id : str
        An id of ``regulus envs`` (see :func:`env_ids`).
    config : str
        TOML text of env overrides (``dt``, ``integrator``, ``[plant]``, ``[task]``,
        ``[measurement]``, ``shield``); empty for the defaults.
    render_mode : None
        regulus envs do not render (``regulus simulate --plot`` draws them).
    """

    metadata = {"render_modes": []}

    def __init__(self, env_id: str, config: str = "", render_mode: Optional[str] = None):
        if render_mode is not None:
            raise ValueError("regulus envs do not render; use `regulus simulate --plot` for pictures")
        self.env_id = env_id
        self._env = _core.Env(env_id, config)
        self.observation_space = _space(self._env.observation_space(), env_id)
        self.action_space = _space(self._env.action_space(), env_id)
        self.render_mode = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is None and not hasattr(self, "_seeded"):
            # Seed the Rust env from Gymnasium's own generator, so an unseeded reset is random.
            seed = int(self.np_random.integers(0, 2**63 - 1))
        self._seeded = True
        state = None if options is None else options.get("state")
        obs = self._env.reset(seed, None if state is None else [float(v) for v in state])
        return obs, {"state": np.asarray(self._env.state())}

    def step(self, action):
        obs, reward, terminated, truncated, cost, elapsed, shield = self._env.step(action)
        info = {"cost": cost, "elapsed_steps": elapsed, "state": np.asarray(self._env.state())}
        if shield is not None:
            corrected, magnitude, infeasible = shield
            info["shield"] = {"corrected": corrected, "magnitude": magnitude, "infeasible": infeasible}
        return obs, float(reward), bool(terminated), bool(truncated), info

    @property
    def state(self) -> np.ndarray:
        """The raw plant state."""
        return np.asarray(self._env.state())

    @property
    def dt(self) -> float:
        """The control interval in seconds."""
        return self._env.dt()


class RegulusVectorEnv(_GymVectorEnv):
    """``num_envs`` copies of a regulus env stepped together in Rust.

    Autoreset is *same-step* (Stable-Baselines3's convention): when a copy's episode ends, the
    returned observation is the next episode's first one, and ``info["final_obs"][i]`` (with
    ``info["_final_obs"][i]`` True) holds the last observation of the ended episode.

    Parameters
    ----------
    env_id : str
        An id of ``regulus envs``.
    num_envs : int
        How many copies.
    config : str
        TOML text of env overrides, as for :class:`RegulusEnv`.
    """

    metadata = {"render_modes": [], "autoreset_mode": "SameStep"}

    def __init__(self, env_id: str, num_envs: int, config: str = ""):
        self._env = _core.VecEnv(env_id, num_envs, config)
        probe = _core.Env(env_id, config)
        self.num_envs = num_envs
        self.single_observation_space = _space(probe.observation_space(), env_id)
        self.single_action_space = _space(probe.action_space(), env_id)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if options:
            raise ValueError("RegulusVectorEnv.reset takes no options; reset a single RegulusEnv to set a state")
        if seed is None and not getattr(self, "_seeded", False):
            # An unseeded first reset is random (as Gymnasium's), not the seed-0 start of every
            # process; later unseeded resets continue the copies' own generators.
            seed = int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> 1)
        self._seeded = True
        return self._env.reset(seed), {}

    def step(self, actions):
        if isinstance(self.single_action_space, spaces.Discrete):
            actions = [int(a) for a in np.asarray(actions).reshape(-1)]
        else:
            actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, final_obs, has_final = self._env.step(actions)
        infos: dict[str, Any] = {}
        if has_final.any():
            infos = {"final_obs": final_obs, "_final_obs": has_final}
        return obs, rewards, terminated, truncated, infos


def env_ids() -> list[str]:
    """Every registered regulus env id.

    Returns
    -------
    list of str
        The ids, as ``regulus envs`` lists them.
    """
    return [i for i, _, _ in _core.env_ids()]


def register_envs() -> None:
    """Registers every env as ``regulus/<id>-v0`` with Gymnasium (done on import)."""
    for env_id, _description, horizon in _core.env_ids():
        name = f"regulus/{env_id}-v0"
        if name not in gym.registry:
            # The Rust env applies its own time limit; Gymnasium's would double it.
            gym.register(id=name, entry_point=RegulusEnv, kwargs={"env_id": env_id}, max_episode_steps=None,
                         disable_env_checker=False)
