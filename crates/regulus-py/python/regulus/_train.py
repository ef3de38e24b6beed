"""Training runs, with the CLI's presets and ``--set`` overrides."""
from __future__ import annotations

import json
import os
import sys
from typing import Any, Callable, Dict, List, Optional, Union

import numpy as np

from . import _core

#: What ``set`` takes: a dict of keys (nested dicts are dotted keys) or ``KEY=VALUE`` strings.
Overrides = Union[None, Dict[str, Any], str, List[str]]


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, str):
        # A TOML basic string: JSON's escapes are TOML's.
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) as a TOML value; "
                    "use a number, a bool, a string or a list of them")


def _flatten(settings: Dict[str, Any], prefix: str = "") -> List[str]:
    out = []
    for key, value in settings.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.extend(_flatten(value, name + "."))
        else:
            out.append(f"{name}={_toml_value(value)}")
    return out


def _overrides(set: Overrides) -> List[str]:
    """``set`` as ``KEY=VALUE`` strings: a dict (nested dicts are dotted keys) or strings."""
    if set is None:
        return []
    if isinstance(set, dict):
        return _flatten(set)
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def train(env_id: str, agent: str, out: Union[str, os.PathLike], *, steps: Optional[int] = None,
          seed: Optional[int] = None, config: Optional[str] = None, set: Overrides = None, resume: bool = False,
          callback: Optional[Callable[[Dict[str, Any]], Optional[bool]]] = None, quiet: bool = True,
          eval_episodes: int = 10) -> Dict[str, Any]:
    """Trains ``agent`` on ``env_id`` into the new run directory ``out``, as ``regulus train``
    does, then scores it as ``regulus eval --json`` does.

    Parameters
    ----------
    env_id, agent : str
        The env (see :func:`env_ids`) and the agent (``dqn``, ``td3``, ``sac``, ``ppo``, ...).
    out : str or path
        The run directory: new (or empty), or the run to continue with ``resume``.
    steps, seed : int, optional
        Replace the config's ``loop.total_steps`` and ``seed``.
    config : str, optional
        TOML text of the whole config. Without it, the tuned preset for the env and agent
        (``configs/ENV.AGENT.toml``, built in, so any directory works), else the agent's
        defaults, exactly as the CLI resolves it.
    set : dict or str or list of str, optional
        Overrides meaning the same as ``--set``: ``{"td3.learning_rate": 1e-3}`` (nested
        dicts are dotted keys) or ``"KEY=VALUE"`` strings.
    resume : bool
        Continue the run in ``out`` bit-exactly (to ``steps`` when given).
    callback : callable, optional
        Called with a progress dict at every episode (off-policy) or rollout (on-policy),
        evaluation and checkpoint (``"event"`` says which; with the counters, the last
        ``"evaluation"`` and ``"update"`` metrics and ``"checkpoint_step"``). Returning
        False stops the run, which keeps a checkpoint to resume. The GIL is released while
        training.
    quiet : bool
        When False, say on stderr which preset or config the run uses.
    eval_episodes : int
        Episodes of the closing evaluation (0: none).

    Returns
    -------
    dict
        The keys of ``regulus eval --json`` (``env``, ``agent``, ``mean_return``,
        ``std_return``, ``returns``, ``lengths``, ``mean_length``, ``success_rate`` on goal
        tasks) when ``eval_episodes`` > 0, with the run's: ``run_dir``, ``steps``,
        ``start_step``, ``episodes`` (trained), ``last_eval``, ``stopped_early``,
        ``interrupted``, ``seconds``, ``preset`` (the preset used, or None) and
        ``config_source``.
    """
    if eval_episodes < 0:
        raise ValueError(f"eval_episodes must be 0 or more, got {eval_episodes}")
    run_dir = os.fspath(out)
    summary: Dict[str, Any] = _core.train(env_id, agent, run_dir, config, steps, seed, _overrides(set), resume,
                                          callback)
    if not quiet and summary.get("config_source"):
        print(f"regulus: training with {summary['config_source']}", file=sys.stderr)
    if eval_episodes > 0:
        summary.update(json.loads(_core.evaluate_run(run_dir, eval_episodes, 0)))
    return summary
