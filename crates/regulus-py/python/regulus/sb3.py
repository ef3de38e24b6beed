"""Stable-Baselines3 on regulus's native vector env.

:class:`RegulusSb3VecEnv` is a ``stable_baselines3.common.vec_env.VecEnv`` whose copies are
stepped together in Rust (:class:`regulus.RegulusVectorEnv`) instead of one Python env at a
time, as ``DummyVecEnv`` does::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from regulus.sb3 import RegulusSb3VecEnv

    venv = VecMonitor(RegulusSb3VecEnv("pendulum-swingup", num_envs=8))
    model = PPO("MlpPolicy", venv, seed=0).learn(100_000)

It follows SB3's ``VecEnv`` conventions: ``reset()`` returns the observations only; ``step``
returns ``(obs, rewards, dones, infos)`` with ``dones = terminated | truncated``; a copy whose
episode ended is reset in the same step, its last observation is in
``infos[i]["terminal_observation"]``, and ``infos[i]["TimeLimit.truncated"]`` says whether it
ended on the time limit rather than by termination. ``seed(s)`` makes the next ``reset()``
seed copy i with ``s + i``, as ``DummyVecEnv`` does with its envs, so the two give the same
episodes for the same seed and actions. Episode statistics (``ep_info_buffer``) need a
``VecMonitor`` around it, as for any ``VecEnv``.

This module imports without Stable-Baselines3; creating the class without it raises an
``ImportError`` that says what to install.
"""
from __future__ import annotations

from typing import Any, Iterable, List, Optional, Union

import numpy as np
from gymnasium import spaces

from . import RegulusVectorEnv

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _VecEnvBase

    _SB3_IMPORT_ERROR: Optional[ImportError] = None
except ImportError as error:  # SB3 (or torch, which it imports) is missing or broken.
    _VecEnvBase = object  # type: ignore[assignment,misc]
    _SB3_IMPORT_ERROR = error

__all__ = ["RegulusSb3VecEnv"]

Indices = Union[None, int, Iterable[int]]


class RegulusSb3VecEnv(_VecEnvBase):  # type: ignore[misc,valid-type]
    """``num_envs`` copies of a regulus env as a Stable-Baselines3 ``VecEnv``.

    ``env`` is an env id (as listed by ``regulus envs``; ``config`` is then the TOML text of
    env overrides, as for :class:`regulus.RegulusEnv`) or an existing
    :class:`regulus.RegulusVectorEnv`, whose ``num_envs`` is used.

    The copies live in Rust, so only attributes that all copies share can be read with
    ``get_attr`` (``observation_space``, ``action_space``, ``render_mode``, ``metadata``,
    ``env_id``, ``spec``); ``set_attr`` and ``env_method`` raise, and ``env_is_wrapped`` is
    False for every copy (no Gymnasium wrapper runs inside). Reset options are not supported:
    to start from given states, use ``DummyVecEnv`` over ``gymnasium.make("regulus/<id>-v0")``.
    """

    def __init__(self, env: Union[str, RegulusVectorEnv], num_envs: int = 1, config: str = ""):
        if _SB3_IMPORT_ERROR is not None:
            raise ImportError(
                "regulus.sb3.RegulusSb3VecEnv needs Stable-Baselines3 and torch "
                f"(`pip install stable-baselines3`); importing it failed: {_SB3_IMPORT_ERROR}"
            ) from _SB3_IMPORT_ERROR
        if isinstance(env, RegulusVectorEnv):
            self.vector_env = env
            self.env_id = getattr(env, "env_id", None)
        else:
            self.vector_env = RegulusVectorEnv(env, num_envs, config)
            self.env_id = env
        self._core = self.vector_env._env
        self._discrete = isinstance(self.vector_env.single_action_space, spaces.Discrete)
        self._actions: Optional[np.ndarray] = None
        super().__init__(
            self.vector_env.num_envs,
            self.vector_env.single_observation_space,
            self.vector_env.single_action_space,
        )

    # -- stepping ------------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        """Resets every copy and returns the observations (``num_envs × obs_dim``, float32).

        Uses the seeds set by :meth:`seed` once (copy i gets ``seed + i``); without them the
        copies continue their own random generators (a first unseeded reset is random).
        """
        if any(self._options):
            self._reset_options()
            raise ValueError(
                "RegulusSb3VecEnv takes no reset options: the native vector env cannot start from "
                "given states; use DummyVecEnv over gymnasium.make('regulus/<id>-v0') for that"
            )
        seed = self._seeds[0]
        if seed is not None:
            if list(self._seeds) != [seed + i for i in range(self.num_envs)]:
                raise ValueError(f"the native vector env seeds copy i with seed + i; got seeds {self._seeds}")
        obs, _ = self.vector_env.reset(seed=seed)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        return obs

    def step(self, actions: np.ndarray):
        """Steps every copy with one action each; returns ``(obs, rewards, dones, infos)``."""
        return self._step(actions)

    def step_async(self, actions: np.ndarray) -> None:
        """Stores the actions of the next :meth:`step_wait` (one per copy)."""
        self._actions = actions

    def step_wait(self):
        """Steps every copy with the actions of :meth:`step_async`; see :meth:`step`."""
        if self._actions is None:
            raise RuntimeError("call step_async (or step) before step_wait")
        actions, self._actions = self._actions, None
        return self._step(actions)

    def _step(self, actions):
        if self._discrete:
            actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64).tolist()
        elif not (isinstance(actions, np.ndarray) and actions.ndim == 2):
            # (The Rust side takes float32 or float64 arrays of shape num_envs × act_dim.)
            actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, final_obs, _ = self._core.step(actions)
        dones = terminated | truncated
        infos: List[dict] = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        ended = dones.tolist()
        if True in ended:
            # These copies were reset in this step: keep their ended episodes' last observations.
            timeouts = (truncated & ~terminated).tolist()
            for i, e in enumerate(ended):
                if e:
                    infos[i] = {"TimeLimit.truncated": timeouts[i], "terminal_observation": final_obs[i]}
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Nothing to release: the copies are freed with the object."""

    # -- attributes ----------------------------------------------------------------------

    def _shared_attr(self, name: str) -> Any:
        shared = {
            "observation_space": self.vector_env.single_observation_space,
            "action_space": self.vector_env.single_action_space,
            "render_mode": None,
            "metadata": {"render_modes": []},
            "env_id": self.env_id,
            "spec": None,
        }
        if name not in shared:
            raise AttributeError(
                f"RegulusSb3VecEnv cannot read `{name}` of its copies: they run in Rust; only "
                f"{', '.join(sorted(shared))} can be read"
            )
        return shared[name]

    def get_attr(self, attr_name: str, indices: Indices = None) -> List[Any]:
        """The value of a copy-invariant attribute, once per selected copy."""
        value = self._shared_attr(attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Indices = None) -> None:
        """Not supported: the copies run in Rust."""
        raise AttributeError(f"RegulusSb3VecEnv cannot set `{attr_name}`: its copies run in Rust")

    def env_method(self, method_name: str, *method_args, indices: Indices = None, **method_kwargs) -> List[Any]:
        """Not supported: the copies run in Rust."""
        raise AttributeError(f"RegulusSb3VecEnv cannot call `{method_name}` on its copies: they run in Rust")

    def env_is_wrapped(self, wrapper_class: type, indices: Indices = None) -> List[bool]:
        """False for every copy: no Gymnasium wrapper runs inside the native vector env."""
        return [False for _ in self._get_indices(indices)]
