"""The finite-MDP solvers."""
from __future__ import annotations

from typing import Optional

from . import _core


def solve(mdp: str = "gridworld", method: str = "vi", gamma: Optional[float] = None,
          noise: Optional[float] = None, living_reward: Optional[float] = None,
          iterations: Optional[int] = None, seed: int = 0):
    """Solves a finite MDP as ``regulus solve`` does.

    Parameters
    ----------
    mdp : str
        ``"gridworld"`` (the slides') or a file: a gridworld map ``.txt``/``.toml``, a graph
        MDP ``.csv``/``.toml``.
    method : {"vi", "pi", "lp", "q-learning", "sarsa", "qac"}
        Value or policy iteration, the linear program, or a tabular learner (``qac``: the
        slides' simple actor-critic).
    gamma, noise, living_reward : float, optional
        Replace the problem's discount, slip noise and reward per step.
    iterations : int, optional
        Sweeps or learning episodes.
    seed : int
        The learners' seed.

    Returns
    -------
    values : list of float
        One per state.
    policy : list of str or None
        The action name per state (None at terminal states).
    """
    return _core.solve(mdp, method, gamma, noise, living_reward, iterations, seed)
