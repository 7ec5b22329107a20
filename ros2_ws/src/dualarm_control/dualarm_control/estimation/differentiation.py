"""Differentiation of sampled joint velocities by a Savitzky-Golay quadratic fit.

Over a window of 2h+1 samples, a quadratic in time is fitted to each joint velocity by
least squares; its value and slope at the centre are the smoothed qd and the acceleration
qdd. The fit is linear-phase: the result belongs to the centre sample, h samples (h dt)
late, with no phase error. Exact for velocities that are quadratic in time; its error is
O(h^2 dt^2 q'''').
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Matrix = NDArray[np.float64]


def savitzky_golay_coefficients(half_window: int, dt: float, at: float = 0.0) -> Matrix:
    """Return the (2, 2h+1) rows giving value and first derivative ``at`` [s] from the centre.

    Least-squares quadratic through samples at tau_i = i dt, i = -h..h: with V the
    Vandermonde matrix [1, tau, tau^2], the coefficients c are pinv(V) times the samples;
    the value at ``at`` is c0 + c1 at + c2 at^2, the slope c1 + 2 c2 at (at = 0: rows 0, 1).
    """
    tau = np.arange(-half_window, half_window + 1) * dt
    vandermonde = np.stack([np.ones_like(tau), tau, tau * tau], axis=1)
    rows = np.linalg.pinv(vandermonde)
    if at == 0.0:
        return rows[:2]
    return np.stack([rows[0] + at * rows[1] + at * at * rows[2], rows[1] + 2.0 * at * rows[2]])
