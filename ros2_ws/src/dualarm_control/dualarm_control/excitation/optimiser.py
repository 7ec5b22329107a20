"""The excitation's design: Fourier coefficients that maximise the load's information.

The design (:func:`optimise`, after Swevers 1997): coefficients of a
:class:`~dualarm_control.trajectory.FourierTrajectory` (at rest at t = 0 by construction: a
basis of the rest conditions' null space, :func:`rest_basis`), maximising log det of the
information (:mod:`dualarm_control.excitation.information`) over the first half second and
the first second (D-optimality; unlike the condition number it does not depend on the
parameters' units, and it needs no guess of the load), subject to both arms' joint position
limits, velocity limits and torque limits with the design load, each with a margin
(:class:`Limits`), by penalties; scipy's L-BFGS-B.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_model import ArmModel
from dualarm_control.excitation.design_cell import DesignCell
from dualarm_control.excitation.design_file import Design
from dualarm_control.excitation.information import log_det, parameter_information

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def rest_basis(harmonics: int) -> Matrix:
    """Return a (2K, 2K - 3) basis B: [a; b] = B z starts at rest for every z (one joint).

    B = D N with D = diag(1 / k^2) (each entry of z then moves the acceleration by about as
    much, which suits the optimiser's steps) and N an orthonormal basis of the null space
    of C D, C the rest conditions sum_k b_k = 0, sum_k k a_k = 0, sum_k k^2 b_k = 0: so
    C B z = 0.
    """
    k = np.arange(1, harmonics + 1, dtype=float)
    zero = np.zeros(harmonics)
    scale = np.concatenate([1.0 / k ** 2, 1.0 / k ** 2])
    conditions = np.array([np.concatenate([zero, np.ones(harmonics)]),
                           np.concatenate([k, zero]), np.concatenate([zero, k * k])])
    null = np.linalg.svd(conditions * scale)[2][3:].T
    return scale[:, None] * null


@dataclass(frozen=True)
class Limits:
    """The margins a design keeps: fractions of each limit it may use [1], a distance [rad]."""

    position_margin: float = 0.05      # from each joint's position limit [rad]
    velocity: float = 0.8              # of the velocity limit
    torque: float = 0.4                # of the torque limit, with the design load: the
                                       # laws' feedback and Strategy 2's compensation ask
                                       # more than the load (docs/identification.md)


@dataclass(frozen=True)
class DesignSettings:
    """What :func:`optimise` searches over and for."""

    harmonics: int = 5                  # K
    base_frequency: float = 1.0         # f_f [Hz]: one period per second
    windows: tuple[float, ...] = (0.5, 1.0)   # log det summed over [0, T] for each T [s]
    grid_step: int = 10                 # samples of dt between two points of the grid
    follower_step: int = 5              # grid points between two follower checks
    limits: Limits = Limits()
    penalty: float = 1000.0             # weight of the limits' squared excess [1]
    starts: int = 1                     # random starts
    iterations: int = 100               # of L-BFGS-B per start
    start_scale: float = 0.05           # of the random z [1]
    step_scale: float = 0.02            # the optimiser's unit of z (its first step) [1]
    bound: float = 0.4                  # |z| at most [1]
    seed: int = 0


class DesignProblem:
    """The objective of :func:`optimise` on one cell: z (n, 2K - 3) -> a number."""

    def __init__(self, cell: DesignCell, q0: Sequence[float], settings: DesignSettings):
        """Fix the grid: one period, every ``grid_step`` samples."""
        self.cell, self.settings = cell, settings
        self.q0 = np.asarray(q0, dtype=float)
        self.basis = rest_basis(settings.harmonics)
        period = 1.0 / settings.base_frequency
        step = settings.grid_step * cell.dt
        self.times = np.arange(0.0, period + 1e-12, step)
        self._ends = [int(round(window / step)) for window in settings.windows]
        k = np.arange(1, settings.harmonics + 1)
        angle = 2.0 * np.pi * settings.base_frequency * np.outer(self.times, k)   # (N, K)
        omega = 2.0 * np.pi * settings.base_frequency * k
        self._sin, self._cos = np.sin(angle), np.cos(angle)
        self._omega = omega

    def coefficients(self, z: Vector) -> tuple[Matrix, Matrix]:
        """Return a, b (n, K) of the flat z."""
        n, harmonics = self.q0.shape[0], self.settings.harmonics
        ab = np.reshape(z, (n, -1)) @ self.basis.T
        return ab[:, :harmonics], ab[:, harmonics:]

    def design(self, z: Vector) -> Design:
        """Return the stored form of z."""
        a, b = self.coefficients(z)
        return Design(tuple(self.q0), self.settings.base_frequency,
                      tuple(map(tuple, a)), tuple(map(tuple, b)))

    def path(self, z: Vector) -> tuple[Matrix, Matrix, Matrix]:
        """Return q, qd, qdd on the grid."""
        a, b = self.coefficients(z)
        s, c, w = self._sin, self._cos, self._omega
        q = self.q0 + s @ a.T + c @ b.T
        qd = (c * w) @ a.T - (s * w) @ b.T
        qdd = -((s * w * w) @ a.T + (c * w * w) @ b.T)
        return q, qd, qdd

    def evaluate(self, z: Vector) -> tuple[float, dict[str, float]]:
        """Return the objective and its parts (log dets per window, penalties)."""
        cell, settings, limits = self.cell, self.settings, self.settings.limits
        q, qd, qdd = self.path(z)
        rows, wrenches, torques = cell.rows(q, qd, qdd)
        parts: dict[str, float] = {}
        value = 0.0
        for window, end in zip(settings.windows, self._ends, strict=True):
            block = rows[:end + 1].reshape(-1, 16)
            information = settings.grid_step * (block.T @ block)
            parts[f'log_det_{window:g}s'] = log_det(parameter_information(information))
            value -= parts[f'log_det_{window:g}s'] / 10.0
        every = slice(None, None, settings.follower_step)
        fq, fqd, fqdd, closure = cell.follower_motion(q[every], qd[every], qdd[every])
        ftorques = cell.follower_torques(fq, fqd, fqdd, wrenches[every])
        excess = [
            np.max(np.abs(torques) / cell.leader.torque_limits, axis=1) / limits.torque,
            np.max(np.abs(ftorques) / cell.follower.torque_limits, axis=1) / limits.torque,
            np.abs(qd) / cell.leader.model.velocityLimit / limits.velocity,
            np.abs(fqd) / cell.follower.model.velocityLimit / limits.velocity,
            1.0 + (limits.position_margin - _margins(q, cell.leader)) / 0.1,
            1.0 + (limits.position_margin - _margins(fq, cell.follower)) / 0.1,
        ]
        penalty = sum(float(np.mean(np.square(np.maximum(ratio - 1.0, 0.0)).sum(axis=-1)))
                      for ratio in excess)
        parts['penalty'] = penalty
        parts['closure'] = closure
        if not closure < 1e-6:            # the follower cannot reach the load
            penalty += 1e3 * (1.0 + closure)
        return value + settings.penalty * penalty, parts


def _margins(q: Matrix, arm: ArmModel) -> Matrix:
    low, high = arm.position_limits
    return np.minimum(q - low, high - q)


def optimise(cell: DesignCell, q0: Sequence[float], settings: DesignSettings | None = None,
             log=None) -> tuple[Design, dict[str, float]]:
    """Return the best design of ``settings.starts`` L-BFGS-B runs, and its parts.

    scipy is needed here only (offline); ``log`` is called with a line per start.
    """
    from scipy.optimize import minimize

    settings = settings or DesignSettings()
    problem = DesignProblem(cell, q0, settings)
    rng = np.random.default_rng(settings.seed)
    size = problem.q0.shape[0] * problem.basis.shape[1]
    best = None
    for start in range(settings.starts):
        unit = settings.step_scale
        y0 = settings.start_scale / unit * rng.standard_normal(size)
        result = minimize(lambda y, unit=unit: problem.evaluate(unit * y)[0], y0,
                          method='L-BFGS-B',
                          bounds=[(-settings.bound / unit, settings.bound / unit)] * size,
                          options={'maxiter': settings.iterations, 'eps': 1e-5},
                          callback=None if log is None else lambda y, start=start, unit=unit: log(
                              f'start {start}: {problem.evaluate(unit * y)[1]}'))
        z = unit * result.x
        value, parts = problem.evaluate(z)
        if log is not None:
            log(f'start {start}: objective {value:.4f} after {result.nit} iterations '
                f'({result.message}): {parts}')
        # a design a little past a margin is within the limits (the test checks them)
        if parts['penalty'] < 1e-3 and (best is None or value < best[0]):
            best = (value, z, parts)
    if best is None:
        raise RuntimeError('no start met the limits: lower start_scale or raise iterations')
    return problem.design(best[1]), best[2]

