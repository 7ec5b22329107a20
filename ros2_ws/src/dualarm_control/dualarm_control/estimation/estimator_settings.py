"""The online estimator's settings, and the load_estimator node's parameters that make them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dualarm_control.config import (
    GRAVITY_PARAMETER,
    ConfigError,
    ParameterSpec,
    role_arm_parameters,
    setting,
    setting_specs,
    settings_from,
)


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator turns samples into an estimate.

    Each field but ``dt`` and ``block`` is a parameter of load_estimator, its spec beside it
    (the unit in its description).
    """

    dt: float = 1e-3                       # sample period [s]: the node's control_period
    filter_half_window: int = setting(
        2, 'Savitzky-Golay half window h (2h+1 samples, h samples late) [1]', 1, 50)
    wrench_delay: float = setting(
        0.0, 'a reading stamped t is of the motion at t - this - wrench_delay_periods '
        "control periods (a sensor chain's latency) [s]", 0.0, 1.0)
    estimate_bias: bool = setting(
        True, 'also estimate the constant offset of the two sensors [bool]')
    leader_noise_sigma: tuple[float, ...] = setting(
        (1.0,) * 6, 'leader sensor noise per axis (weights the rows) [N, N m]', 1e-12, 1e6,
        lengths=(6,))
    follower_noise_sigma: tuple[float, ...] = setting(
        (1.0,) * 6, 'follower sensor noise per axis [N, N m]', 1e-12, 1e6, lengths=(6,))
    forgetting: float = setting(
        1.0, 'lambda: a sample weighs lambda^age; 1 keeps all [1]', 1e-6, 1.0,
        read_only=False)
    min_samples: int = setting(
        200, 'samples before the estimate can be more than collecting [1]', 1, 10**9)
    start_time: float = setting(
        0.0, 'samples stamped before this are not used (the load still on its fixture) [s]',
        0.0, 1e6)
    max_condition: float = setting(
        1e4, 'above this condition number the data are ill-conditioned [1]', 1.0 + 1e-9,
        1e12)
    converged_mass_rel_std: float = setting(
        0.005, 'converged once std(m) / m is below this [1]', 1e-9, 1.0)
    block: int = 256                       # samples per update of the residual sums and
                                           # of the outlier gate's reference
    consistency_gate: float = setting(
        3.0, 'an estimate no rigid body has is moved onto the nearest one that is if the move '
        'is at most this Mahalanobis distance, else inconsistent; 0: never moved [1]',
        0.0, 1e6)
    correlation_window: int = setting(
        2000, 'samples whose residuals estimate the serial correlation that inflates the '
        'covariance (1.6 kB each) [1]', 1, 10**5)
    correlation_batch: int = setting(
        0, 'batch length of those batch means; 0: sqrt of the samples in the window, 1: '
        'residuals taken as white (no inflation) [1]', 0, 10**5)
    leader_sensor_range: tuple[float, ...] = setting(
        (1e9,) * 6, 'a leader reading at or beyond this on any axis is saturated, its sample '
        'skipped [N, N m]', 1e-9, 1e12, lengths=(6,))
    follower_sensor_range: tuple[float, ...] = setting(
        (1e9,) * 6, 'a follower reading at or beyond this on any axis is saturated, its '
        'sample skipped [N, N m]', 1e-9, 1e12, lengths=(6,))
    outlier_gate: float = setting(
        50.0, 'a sample whose whitened residual has a chi-square (6 dof) above this is an '
        'outlier and skipped (50: p = 4.7e-9 for a good one) [1]', 10.0, 1e12)
    drift_window: float = setting(
        0.5, 'the covariance grows until the least-squares solution moved by at most '
        'drift_sigmas of its standard deviations over this much data time back (a transient '
        'the residuals do not show as correlated); 0: off [s]', 0.0, 1e3)
    drift_sigmas: float = setting(
        2.0, 'the largest move over drift_window, in standard deviations [1]', 1e-6, 1e6)
    model_sensitivity: bool = setting(
        True, "add to the covariance the solution's first-order move were the accelerations "
        'differentiated over the window of filter_half_window - 1 (a model error the '
        'residuals cannot show) [bool]')

    def __post_init__(self) -> None:
        """Refuse settings the estimator cannot run with, naming the field."""
        checks = (
            ('dt', self.dt > 0 and np.isfinite(self.dt), '> 0 s'),
            ('filter_half_window', 1 <= self.filter_half_window <= 50, 'in [1, 50]'),
            ('wrench_delay', 0.0 <= self.wrench_delay <= 50 * self.dt, 'in [0, 50 dt] s'),
            ('forgetting', 0.0 < self.forgetting <= 1.0, 'in (0, 1]'),
            ('min_samples', self.min_samples >= 1, '>= 1'),
            ('max_condition', self.max_condition > 1.0, '> 1'),
            ('converged_mass_rel_std', self.converged_mass_rel_std > 0.0, '> 0'),
            ('block', 1 <= self.block <= 10000, 'in [1, 10000]'),
            ('consistency_gate', self.consistency_gate >= 0.0, '>= 0'),
            ('correlation_window', 1 <= self.correlation_window <= 10**5, 'in [1, 1e5]'),
            ('correlation_batch', 0 <= self.correlation_batch <= self.correlation_window,
             'in [0, correlation_window]'),
            ('outlier_gate', self.outlier_gate >= 10.0, '>= 10 (inf: off)'),
            ('drift_window', 0.0 <= self.drift_window <= 1e3, 'in [0, 1000] s'),
            ('drift_sigmas', self.drift_sigmas > 0.0, '> 0'),
        )
        for name, ok, accepted in checks:
            if not ok:
                raise ValueError(f'{name} must be {accepted}, got {getattr(self, name)!r}')
        for name in ('leader_noise_sigma', 'follower_noise_sigma'):
            sigma = np.asarray(getattr(self, name), dtype=float)
            if sigma.shape != (6,) or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
                raise ValueError(f'{name} needs 6 values > 0 [N, N m], got '
                                 f'{getattr(self, name)!r}')
        for name in ('leader_sensor_range', 'follower_sensor_range'):
            limit = np.asarray(getattr(self, name), dtype=float)
            if limit.shape != (6,) or np.any(np.isnan(limit)) or np.any(limit <= 0):
                raise ValueError(f'{name} needs 6 values > 0 [N, N m] (inf: off), got '
                                 f'{getattr(self, name)!r}')


def estimator_parameters():
    """Return the load_estimator node's parameter specs (units in the descriptions)."""
    from dualarm_control.exchange import control_period_parameter

    return (role_arm_parameters('leader', exclude=('torque_limits',))
            + role_arm_parameters('follower', exclude=('torque_limits',)) + (
        GRAVITY_PARAMETER,
        control_period_parameter(),
        ParameterSpec('wrench_delay_periods', 0.0,
                      'more delay, in control periods: 0.5 pairs a reading with the middle of '
                      'the period over which a held command kept the acceleration about '
                      "constant (the simulator's) [1]", 0.0, 50.0),
        ParameterSpec('publish_period', 0.1,
                      'publish /load_estimate every this much data time [s]', 1e-3, 1e3),
    ) + setting_specs(EstimatorSettings))


def settings_from_parameters(values) -> EstimatorSettings:
    """Return the core's settings from the node's parameter values (ConfigError if bad)."""
    period = float(values['control_period'])
    try:
        return settings_from(EstimatorSettings, values, dt=period, wrench_delay=(
            float(values['wrench_delay']) + float(values['wrench_delay_periods']) * period))
    except ValueError as error:
        raise ConfigError(f'load estimator parameter {error}') from error
