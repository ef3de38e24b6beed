"""Trained policies: loading, SB3-style ``predict``, evaluation and simulation."""
from __future__ import annotations

import json
import os
import warnings
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np
from gymnasium import spaces

from . import _core
from ._envs import _space


class Policy:
    """The trained policy of a run directory (see :func:`load`).

    Attributes
    ----------
    env_id : str
        The env the policy was trained on.
    agent : str
        The agent's name (or the hybrid's).
    observation_space, action_space : gymnasium.spaces.Space
        What it takes and gives, as the env's own spaces.
    """

    def __init__(self, core: Any):
        self._core = core
        self.env_id: str = core.env_id
        self.agent: str = core.agent
        self.observation_space: spaces.Space = _space(core.observation_space(), core.env_id)
        self.action_space: spaces.Space = _space(core.action_space(), core.env_id)

    def __repr__(self) -> str:
        return f"<regulus.Policy {self.agent} on {self.env_id}>"

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> Tuple[np.ndarray, None]:
        """The actions for one observation or a batch, as Stable-Baselines3's ``predict``.

        Parameters
        ----------
        observation : array_like
            One observation of shape ``observation_space.shape`` or a batch of shape
            ``(n, *observation_space.shape)``, of any float dtype.
        state, episode_start : None
            For SB3's signature; regulus's policies keep no recurrent state.
        deterministic : bool
            ``True``: the agent's deterministic action (the mean, the greedy action).
            ``False``: one drawn from its distribution, as SB3 does — SAC's squashed
            Gaussian, PPO's and A2C's Gaussian (clipped to the box; gSDE's state-dependent
            one) or categorical, DQN's ε-greedy with its final ε; TD3, DDPG and the LQR act
            the same either way. The draws come from the policy's own generator
            (:meth:`set_random_seed`).

        Returns
        -------
        actions : numpy.ndarray
            In the env's action units: shape ``action_space.shape`` (a 0-d int64 array for a
            discrete action) for one observation, with a leading ``n`` for a batch.
        state : None

        Raises
        ------
        ValueError
            For a wrongly shaped observation (the message gives the expected shape), or one
            that holds NaN or infinity.
        """
        if state is not None:
            raise ValueError("regulus policies keep no recurrent state; pass state=None")
        obs = np.asarray(observation, dtype=np.float64)
        shape = tuple(self.observation_space.shape or ())
        single = obs.shape == shape
        if not single and not (obs.ndim == len(shape) + 1 and obs.shape[1:] == shape):
            raise ValueError(f"expected an observation of shape {shape} or a batch of shape (n, {', '.join(map(str, shape))}), "
                             f"got shape {obs.shape}")
        batch = obs.reshape(1 if single else obs.shape[0], -1)
        bad = ~np.isfinite(batch)
        if bad.any():
            row, col = (int(i) for i in np.argwhere(bad)[0])
            where = f"element {col}" if single else f"row {row}, element {col}"
            raise ValueError(f"observation {where} is {batch[row, col]}: a policy acts on finite numbers only")
        actions = self._core.predict_batch(np.ascontiguousarray(batch), bool(deterministic))
        if isinstance(self.action_space, spaces.Discrete):
            out = actions[:, 0].astype(np.int64)
            return (np.asarray(out[0]) if single else out), None
        out = actions.astype(self.action_space.dtype)
        return (out[0] if single else out.reshape((-1,) + tuple(self.action_space.shape))), None

    def set_random_seed(self, seed: int) -> None:
        """Reseeds the draws of ``predict(..., deterministic=False)`` (seed 0 at load). A gSDE
        policy draws its exploration matrix afresh from it; until the next reseed, it keeps
        that matrix, as SB3's keeps it until ``reset_noise``."""
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self._core.set_random_seed(int(seed))

    def predict_state(self, state: Sequence[float]) -> Union[int, np.ndarray]:
        """The deterministic action for a raw plant state (observed through the env's own
        observation transform): an int for a discrete action, else a float64 array."""
        return self._core.predict_state([float(v) for v in state])


def load(run_dir: Union[str, os.PathLike], hybrid: bool = False, discrete: bool = False) -> Policy:
    """The trained policy of a run directory.

    Parameters
    ----------
    run_dir : str or path
        A run directory made by :func:`train` or ``regulus train``.
    hybrid : bool
        The thesis's hybrid instead: u = LF·u_LQR + (1 − LF)·u_RL, with the env's LQR.
    discrete : bool
        With ``hybrid``, the LQR designed by the DARE at the env's step.

    Returns
    -------
    Policy
    """
    return Policy(_core.load(os.fspath(run_dir), hybrid, discrete))


def evaluate(run_or_policy: Union[str, os.PathLike, Policy], env_id: Optional[str] = None, episodes: int = 10,
             seed: int = 0, deterministic: bool = True) -> Dict[str, Any]:
    """Scores a run's policy over whole episodes, as ``regulus eval --json`` does (stepped in
    Rust); episode k starts from the reset seeded ``seed + k``.

    Parameters
    ----------
    run_or_policy : str, path or Policy
        A run directory, or a policy from :func:`load` (a hybrid one included).
    env_id : str, optional
        Another env to score it on (with its default settings); a run directory is always
        scored on its own env.
    episodes : int
        How many episodes.
    seed : int
        The first episode's reset seed.
    deterministic : bool
        ``False`` samples every action from the policy (see :meth:`Policy.predict`), each
        episode's draws seeded by its reset seed; ``regulus eval --stochastic``.

    Returns
    -------
    dict
        ``env``, ``agent``, ``mean_return``, ``std_return``, ``returns``, ``lengths``,
        ``mean_length``, ``deterministic``, and ``success_rate`` on tasks with a goal.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    deterministic = bool(deterministic)
    if isinstance(run_or_policy, Policy):
        return json.loads(run_or_policy._core.evaluate(episodes, seed, env_id, deterministic))
    if env_id is not None:
        return evaluate(load(run_or_policy), env_id, episodes, seed, deterministic)
    return json.loads(_core.evaluate_run(os.fspath(run_or_policy), episodes, seed, deterministic))


def simulate(env_id: str, policy: Union[str, os.PathLike] = "random", steps: Optional[int] = None, seed: int = 0,
             init: Optional[Sequence[float]] = None, hybrid: bool = False, discrete: bool = False,
             shield: Optional[str] = None, config: str = "") -> Dict[str, np.ndarray]:
    """One recorded episode, as ``regulus simulate`` runs it.

    Parameters
    ----------
    env_id : str
        The env.
    policy : str or path
        ``"zero"``, ``"random"``, ``"lqr"``, ``"lqg"``, ``"lqg-ekf"``, ``"lqr-fd"``, or a run
        directory (its trained policy).
    steps : int, optional
        Most steps (default: the env's horizon); the episode may end sooner.
    seed : int
        Seed of the env's reset and the policy's generator.
    init : sequence of float, optional
        An exact initial plant state, in the plant's state order.
    hybrid : bool
        With a run directory: the thesis's hybrid of its policy and the LQR.
    discrete : bool
        The LQR's discrete design (DARE at the env's step), for ``"lqr"`` and the hybrid.
    shield : {"lqr", "cbf"}, optional
        A safety filter between the policy and the plant.
    config : str
        TOML text of env overrides (not for a run directory).

    Returns
    -------
    dict of numpy.ndarray
        The columns of ``regulus simulate --out``'s CSV: ``step`` (int64), ``t``, the plant's
        states, the actions, ``reward``, ``terminated`` and ``truncated`` (bool).
    """
    names, rows, notes, _ending, _corrected = _core.simulate(
        env_id, os.fspath(policy), steps, seed, None if init is None else [float(v) for v in init], hybrid,
        discrete, shield, config)
    for note in notes:
        warnings.warn(note, stacklevel=2)
    out: Dict[str, np.ndarray] = {}
    for i, name in enumerate(names):
        column = rows[:, i]
        if name == "step":
            out[name] = column.astype(np.int64)
        elif name in ("terminated", "truncated"):
            out[name] = column != 0
        else:
            out[name] = column.copy()
    return out
