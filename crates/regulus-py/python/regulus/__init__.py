"""regulus from Python: every regulus env as a Gymnasium env, a native vector env, the LQR
design, the MDP solvers and the trainers (the Rust core is ``regulus._core``).

>>> import gymnasium as gym, regulus
>>> env = gym.make("regulus/cartpole-balance-v0")
>>> obs, info = env.reset(seed=0)
"""
from __future__ import annotations

from typing import Any, Callable, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv as _GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _core

__all__ = ["RegulusEnv", "RegulusVectorEnv", "env_ids", "lqr", "lqe", "dlqe", "solve", "train", "load", "register_envs"]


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
    """A regulus env (``env_id`` as listed by ``regulus envs``) with Gymnasium's API.

    ``config`` is the TOML text of env overrides (``dt``, ``integrator``, ``[plant]``,
    ``[task]``). ``reset(options={"state": [...]})`` starts from an exact plant state.
    Observations are float32, like Gymnasium's classic-control envs.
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
    """Every registered regulus env id."""
    return [i for i, _, _ in _core.env_ids()]


def register_envs() -> None:
    """Registers every env as ``regulus/<id>-v0`` with Gymnasium (done on import)."""
    for env_id, _description, horizon in _core.env_ids():
        name = f"regulus/{env_id}-v0"
        if name not in gym.registry:
            # The Rust env applies its own time limit; Gymnasium's would double it.
            gym.register(id=name, entry_point=RegulusEnv, kwargs={"env_id": env_id}, max_episode_steps=None,
                         disable_env_checker=False)


def lqr(env_id: str, discrete: bool = False, dt: Optional[float] = None, q=None, r=None) -> np.ndarray:
    """The LQR gain K (u = u* − K(x − x*)) for a regulus env's plant, Q and R from its cost."""
    return _core.lqr(env_id, discrete, dt, None if q is None else list(q), None if r is None else list(r))


def _matrix(x) -> np.ndarray:
    return np.atleast_2d(np.asarray(x, dtype=np.float64))


def _poles(pairs) -> np.ndarray:
    return np.array([complex(re, im) for re, im in pairs])


def lqe(A, G, C, QN, RN):
    """The continuous Kalman gain, as python-control's ``lqe``: returns (L, P, E) with
    L = P Cᵀ RN⁻¹, P the error covariance and E the estimator poles eig(A − LC)."""
    L, P, E = _core.lqe(*(_matrix(m) for m in (A, G, C, QN, RN)))
    return L, P, _poles(E)


def dlqe(A, G, C, QN, RN, filter_gains: bool = False):
    """The discrete Kalman gains, as python-control's ``dlqe``: returns (L, P, E) with the
    predictor gain L, the a-priori error covariance P and the poles E = eig(A − LC); with
    ``filter_gains=True`` also MATLAB's filter gain M (L = A M) and the a-posteriori covariance
    Z: (L, P, E, M, Z)."""
    L, M, P, Z, E = _core.dlqe(*(_matrix(m) for m in (A, G, C, QN, RN)))
    return (L, P, _poles(E), M, Z) if filter_gains else (L, P, _poles(E))


def solve(mdp: str = "gridworld", method: str = "vi", gamma: Optional[float] = None,
          noise: Optional[float] = None, living_reward: Optional[float] = None,
          iterations: Optional[int] = None, seed: int = 0):
    """Solves a finite MDP as ``regulus solve`` does: the slides' gridworld or a file (gridworld
    map ``.txt``/``.toml``, graph MDP ``.csv``/``.toml``), by ``method`` ("vi", "pi", "lp",
    "q-learning", "sarsa" or "qac", the slides' simple actor-critic); returns (values,
    policy), one entry per state."""
    return _core.solve(mdp, method, gamma, noise, living_reward, iterations, seed)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, str):
        # A TOML basic string: JSON's escapes are TOML's.
        import json
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) as a TOML value; "
                    "use a number, a bool, a string or a list of them")


def _flatten(settings: dict, prefix: str = "") -> list:
    out = []
    for key, value in settings.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.extend(_flatten(value, name + "."))
        else:
            out.append(f"{name}={_toml_value(value)}")
    return out


def _overrides(set) -> list:
    """``set`` as ``KEY=VALUE`` strings: a dict (nested dicts are dotted keys) or strings."""
    if set is None:
        return []
    if isinstance(set, dict):
        return _flatten(set)
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def train(env_id: str, agent: str, out: str, *, steps: Optional[int] = None, seed: Optional[int] = None,
          config: Optional[str] = None, set=None, resume: bool = False,
          callback: Optional[Callable[[dict], Optional[bool]]] = None, quiet: bool = True) -> dict:
    """Trains ``agent`` on ``env_id`` into the new run directory ``out``, as ``regulus train``
    does: with ``config`` (TOML text) when given, else the tuned preset for the env and agent
    (``configs/ENV.AGENT.toml``; the presets are built in, so any directory works), else the
    agent's defaults; ``steps`` and ``seed`` then replace the config's, and ``set`` (a dict
    such as ``{"td3.learning_rate": 1e-3}``, nested dicts allowed, or ``"KEY=VALUE"``
    strings) means the same as ``--set``. ``resume=True`` continues the run in ``out`` (to
    ``steps`` when given) bit-exactly.

    The GIL is released while training. ``callback(progress)`` is called with a dict at every
    episode (off-policy) or rollout (on-policy), evaluation and checkpoint (its ``"event"``
    says which, with the counters, the last ``"evaluation"`` and ``"update"`` metrics and
    ``"checkpoint_step"``); returning False stops the run, which keeps a checkpoint to resume.

    Returns a summary dict: steps, episodes, last_eval, seconds, run_dir, and ``preset`` (the
    preset used, or None) with ``config_source``."""
    summary = _core.train(env_id, agent, str(out), config, steps, seed, _overrides(set), resume, callback)
    if not quiet and summary.get("config_source"):
        import sys
        print(f"regulus: training with {summary['config_source']}", file=sys.stderr)
    return summary


def load(run_dir: str, hybrid: bool = False, discrete: bool = False):
    """The trained policy of a run directory, with ``predict(obs)`` (env action units) and
    ``predict_state(state)`` (a raw plant state, observed through the env); with ``hybrid``
    the thesis's blend LF·u_LQR + (1 − LF)·u_RL of it and the env's LQR (``discrete``: the
    LQR designed by the DARE at the env's step)."""
    return _core.load(run_dir, hybrid, discrete)


def export(run_dir: str, format: str, path: str, hybrid: bool = False, discrete: bool = False,
           force: bool = False) -> dict:
    """Writes the run's controller (with ``hybrid``, the thesis's hybrid) as ``format``
    "onnx" (the file ``path``) or "c" (``path`` without extension: PATH.h and PATH.c), as
    ``regulus export`` does; the action comes out in physical units. Existing files are kept
    unless ``force``. Returns the files written, the dimensions, the action map
    (``action_low``/``action_high``: the env's action box; ``action_scale``: physical units per
    action unit) and the metadata."""
    return _core.export(run_dir, format, path, hybrid, discrete, force)


register_envs()
