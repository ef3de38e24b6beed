"""The LQR design and the steady-state Kalman estimators."""
from __future__ import annotations

from typing import Optional

import numpy as np

from . import _core


def lqr(env_id: str, discrete: bool = False, dt: Optional[float] = None, q=None, r=None) -> np.ndarray:
    """The LQR gain for a regulus env's plant, Q and R from its cost (as ``regulus lqr``).

    Parameters
    ----------
    env_id : str
        A regulus env built on a plant (see :func:`env_ids`).
    discrete : bool
        The discrete design (the DARE) at step ``dt`` instead of the continuous one (the CARE).
    dt : float, optional
        The discrete design's step (default: the env's control interval).
    q, r : sequence of float, optional
        Diagonals replacing the cost's Q and R.

    Returns
    -------
    numpy.ndarray
        K (m × n), for u = u* − K(x − x*) in the plant's units.
    """
    return _core.lqr(env_id, discrete, dt, None if q is None else list(q), None if r is None else list(r))


def _matrix(x) -> np.ndarray:
    return np.atleast_2d(np.asarray(x, dtype=np.float64))


def _poles(pairs) -> np.ndarray:
    return np.array([complex(re, im) for re, im in pairs])


def lqe(A, G, C, QN, RN):
    """The continuous steady-state Kalman gain, as python-control's ``lqe``.

    Parameters
    ----------
    A, G, C : array_like
        ẋ = A x + B u + G w, y = C x + v.
    QN, RN : array_like
        The covariances of the process noise w and the measurement noise v.

    Returns
    -------
    L : numpy.ndarray
        The gain, P Cᵀ RN⁻¹.
    P : numpy.ndarray
        The error covariance.
    E : numpy.ndarray
        The estimator poles, eig(A − LC).
    """
    L, P, E = _core.lqe(*(_matrix(m) for m in (A, G, C, QN, RN)))
    return L, P, _poles(E)


def dlqe(A, G, C, QN, RN, filter_gains: bool = False):
    """The discrete steady-state Kalman gains, as python-control's ``dlqe``.

    Parameters
    ----------
    A, G, C : array_like
        x⁺ = A x + B u + G w, y = C x + v.
    QN, RN : array_like
        The covariances of w and v.
    filter_gains : bool
        Also return MATLAB's filter gain M and the a-posteriori covariance Z.

    Returns
    -------
    L : numpy.ndarray
        The predictor gain (L = A M).
    P : numpy.ndarray
        The a-priori error covariance.
    E : numpy.ndarray
        The poles, eig(A − LC).
    M, Z : numpy.ndarray
        With ``filter_gains``: the filter gain and the a-posteriori covariance.
    """
    L, M, P, Z, E = _core.dlqe(*(_matrix(m) for m in (A, G, C, QN, RN)))
    return (L, P, _poles(E), M, Z) if filter_gains else (L, P, _poles(E))
