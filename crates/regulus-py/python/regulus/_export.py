"""A trained (or hybrid) controller written as ONNX or C."""
from __future__ import annotations

import os
from typing import Any, Dict, Union

from . import _core


def export(run_dir: Union[str, os.PathLike], format: str, path: Union[str, os.PathLike], hybrid: bool = False,
           discrete: bool = False, force: bool = False) -> Dict[str, Any]:
    """Writes a run's controller as ``regulus export`` does; the action comes out in physical
    units.

    Parameters
    ----------
    run_dir : str or path
        A run directory made by :func:`train` or ``regulus train``.
    format : {"onnx", "c"}
        ONNX (the file ``path``) or C (``path`` without extension: PATH.h and PATH.c, no
        allocation, for a microcontroller).
    path : str or path
        Where to write.
    hybrid : bool
        The thesis's hybrid of the trained policy and the env's LQR instead.
    discrete : bool
        With ``hybrid``, the LQR designed by the DARE at the env's step.
    force : bool
        Replace existing files (otherwise they are kept and this raises).

    Returns
    -------
    dict
        ``files`` written, ``obs_dim``, ``state_dim``, ``act_dim``, ``discrete``, the action
        map (``action_low``/``action_high``: the env's action box; ``action_scale`` and
        ``action_offset``: physical units per action unit), ``has_state`` and ``metadata``.
    """
    return _core.export(os.fspath(run_dir), format, os.fspath(path), hybrid, discrete, force)
