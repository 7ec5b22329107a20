"""An estimate's status: the codes, their names, and the rule and message that choose one."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.uncertainty import standard_deviations

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

PARAMETER_NAMES = ('m', 'm cx', 'm cy', 'm cz', 'Ixx', 'Ixy', 'Ixz', 'Iyy', 'Iyz', 'Izz')
BIAS_NAMES = ('bias fx', 'bias fy', 'bias fz', 'bias tx', 'bias ty', 'bias tz')

COLLECTING, CONVERGED, ILL_CONDITIONED, FROZEN, INCONSISTENT = 0, 1, 2, 3, 4
STATUS_NAMES = {COLLECTING: 'collecting', CONVERGED: 'converged',
                ILL_CONDITIONED: 'ill_conditioned', FROZEN: 'frozen',
                INCONSISTENT: 'inconsistent'}


def status_and_message(settings: EstimatorSettings, samples: int, frozen: bool,
                       covariance: Matrix, condition: float, inflation: float,
                       vt: Matrix, parameters: Vector, raw: Vector, consistent: bool,
                       distance: float, failure: str, drift_watched: bool
                       ) -> tuple[int, str]:
    """Return the status and message; ``vt``: the column-scaled W's right singular vectors.

    Frozen on request; collecting below ``min_samples``; ill-conditioned when the
    condition number is not below ``max_condition`` (the motion does not identify all the
    unknowns: the message names the least excited ones); inconsistent when not
    ``consistent``: no rigid body has ``raw`` and the nearest L that is lies more than
    ``consistency_gate`` standard deviations away (``distance``, Mahalanobis; nan when
    none was found, for ``failure``); collecting while the mass's relative standard
    deviation is above ``converged_mass_rel_std``, or while the drift check has not yet
    watched the solution over a whole ``drift_window`` (``drift_watched`` false: how far a
    transient moves it is not seen yet); else converged. ``parameters`` is the L reported:
    ``raw`` or its projection onto the consistent set.
    """
    names = PARAMETER_NAMES + (BIAS_NAMES if settings.estimate_bias else ())
    if frozen:
        return FROZEN, f'frozen at {samples} samples'
    if samples < settings.min_samples:
        return COLLECTING, f'{samples} of {settings.min_samples} samples'
    if not condition < settings.max_condition:
        weakest = np.argsort(-np.abs(vt[-1]))[:3]
        return ILL_CONDITIONED, (
            f'condition number {condition:.3g} > {settings.max_condition:g}: the motion '
            f'does not identify {", ".join(names[i] for i in weakest)} (least excited '
            'direction); rotate the load about more axes')
    if not consistent:
        nearest = (f'none near ({failure})' if np.isnan(distance) else
                   f'the nearest that is lies {distance:.3g} standard deviations away '
                   f'(Mahalanobis) > consistency_gate {settings.consistency_gate:g}')
        return INCONSISTENT, ('no rigid body has these parameters (pseudo-inertia not '
                              f'positive definite): {nearest}')
    std = standard_deviations(covariance[:10, :10])
    mass_std = float(std[0])
    relative = mass_std / parameters[0]
    notes = f', covariance inflation {inflation:.3g}'
    if distance > 0.0:                             # consistent here: projected
        moves = np.abs(parameters - raw) / np.where(std > 0, std, np.inf)
        worst = int(np.argmax(moves))
        notes += (f'; projected onto the physically consistent set: Mahalanobis distance '
                  f'{distance:.3g} <= {settings.consistency_gate:g}, largest move '
                  f'{moves[worst]:.2g} std ({PARAMETER_NAMES[worst]})')
    if relative > settings.converged_mass_rel_std:
        return COLLECTING, (f'std(m)/m = {relative:.3g} > '
                            f'{settings.converged_mass_rel_std:g}{notes}')
    if not drift_watched:
        return COLLECTING, (f'std(m)/m = {relative:.3g}, but the drift check has not yet '
                            f'watched the solution over drift_window '
                            f'{settings.drift_window:g} s{notes}')
    return CONVERGED, (f'{samples} samples, condition {condition:.3g}, std(m)/m '
                       f'{relative:.2g}{notes}')


def rejections_note(rejected_outliers: int, rejected_saturated: int,
                    outlier_gate: float) -> str:
    """Return the message's note of the samples skipped, if any."""
    notes = []
    if rejected_outliers:
        notes.append(f'{rejected_outliers} outliers (chi-square > {outlier_gate:g})')
    if rejected_saturated:
        notes.append(f'{rejected_saturated} saturated readings')
    return f'; skipped {" and ".join(notes)}' if notes else ''
