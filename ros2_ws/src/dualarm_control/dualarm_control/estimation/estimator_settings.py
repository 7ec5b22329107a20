"""The online estimator's settings, and the load_estimator node's parameters that make them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EstimatorSettings:
    """How the estimator turns samples into an estimate (units in each comment)."""

    dt: float = 1e-3                       # sample period [s]
    filter_half_window: int = 2            # h of the Savitzky-Golay window (2h+1 samples)
    wrench_delay: float = 0.0              # a reading stamped t is of the motion at t - this [s]
    estimate_bias: bool = True             # also estimate the combined sensor offset
    leader_noise_sigma: tuple[float, ...] = (1.0,) * 6    # [N, N m] per axis
    follower_noise_sigma: tuple[float, ...] = (1.0,) * 6  # [N, N m] per axis
    forgetting: float = 1.0                # lambda: old samples weigh lambda^age [1]
    min_samples: int = 200                 # before any status but collecting
    start_time: float = 0.0                # samples stamped before this are not used [s]
    max_condition: float = 1e4             # above: ill-conditioned [1]
    converged_mass_rel_std: float = 0.005  # std(m) / m below: converged [1]
    block: int = 256                       # samples per update of the residual sums and
                                           # of the outlier gate's reference
    consistency_gate: float = 3.0          # largest Mahalanobis distance of the move onto
                                           # the consistent set still reported [1]
    correlation_window: int = 2000         # samples whose residuals give the inflation
    correlation_batch: int = 0             # batch means' length; 0: sqrt(n); 1: white
    leader_sensor_range: tuple[float, ...] = (1e9,) * 6    # saturated at |w| >= [N, N m]
    follower_sensor_range: tuple[float, ...] = (1e9,) * 6  # saturated at |w| >= [N, N m]
    outlier_gate: float = 50.0             # chi-square (6 dof) above: an outlier [1]
    drift_window: float = 0.5              # the solution's moves over this back [s]; 0: off
    drift_sigmas: float = 2.0              # ... are at most this many std [1]
    model_sensitivity: bool = True         # add the solution's move to the window of h - 1
                                           # to the covariance (model_sensitivity.py)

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
    from dualarm_control.config import ParameterSpec, role_arm_parameters
    from dualarm_control.exchange import control_period_parameter

    default = EstimatorSettings()
    return (role_arm_parameters('leader', exclude=('gravity', 'torque_limits'))
            + role_arm_parameters('follower', (0.8, 0.0, 0.3),
                                  exclude=('gravity', 'torque_limits')) + (
        ParameterSpec('gravity', [0.0, 0.0, -9.81], 'gravity in world [m/s^2]; zeros: off',
                      lengths=(3,)),
        control_period_parameter(),
        ParameterSpec('filter_half_window', default.filter_half_window,
                      'Savitzky-Golay half window h (2h+1 samples, h samples late) [1]', 1, 50),
        ParameterSpec('wrench_delay', default.wrench_delay,
                      'a reading stamped t is of the motion at t - this - wrench_delay_periods '
                      "control periods (a sensor chain's latency) [s]", 0.0, 1.0),
        ParameterSpec('wrench_delay_periods', 0.0,
                      'more delay, in control periods: 0.5 pairs a reading with the middle of '
                      'the period over which a held command kept the acceleration about '
                      "constant (the simulator's) [1]", 0.0, 50.0),
        ParameterSpec('estimate_bias', default.estimate_bias,
                      'also estimate the constant offset of the two sensors [bool]'),
        ParameterSpec('leader_noise_sigma', list(default.leader_noise_sigma),
                      'leader sensor noise per axis (weights the rows) [N, N m]', 1e-12, 1e6,
                      lengths=(6,)),
        ParameterSpec('follower_noise_sigma', list(default.follower_noise_sigma),
                      'follower sensor noise per axis [N, N m]', 1e-12, 1e6, lengths=(6,)),
        ParameterSpec('forgetting', default.forgetting,
                      'lambda: a sample weighs lambda^age; 1 keeps all [1]', 1e-6, 1.0,
                      read_only=False),
        ParameterSpec('min_samples', default.min_samples,
                      'samples before the estimate can be more than collecting [1]', 1, 10**9),
        ParameterSpec('start_time', default.start_time,
                      'samples stamped before this are not used (the load still on its '
                      'fixture) [s]', 0.0, 1e6),
        ParameterSpec('max_condition', default.max_condition,
                      'above this condition number the data are ill-conditioned [1]',
                      1.0 + 1e-9, 1e12),
        ParameterSpec('converged_mass_rel_std', default.converged_mass_rel_std,
                      'converged once std(m) / m is below this [1]', 1e-9, 1.0),
        ParameterSpec('consistency_gate', default.consistency_gate,
                      'an estimate no rigid body has is moved onto the nearest one that is if '
                      'the move is at most this Mahalanobis distance, else inconsistent; '
                      '0: never moved [1]', 0.0, 1e6),
        ParameterSpec('correlation_window', default.correlation_window,
                      'samples whose residuals estimate the serial correlation that inflates '
                      'the covariance (1.6 kB each) [1]', 1, 10**5),
        ParameterSpec('correlation_batch', default.correlation_batch,
                      'batch length of those batch means; 0: sqrt of the samples in the window, '
                      '1: residuals taken as white (no inflation) [1]', 0, 10**5),
        ParameterSpec('leader_sensor_range', list(default.leader_sensor_range),
                      'a leader reading at or beyond this on any axis is saturated, its '
                      'sample skipped [N, N m]', 1e-9, 1e12, lengths=(6,)),
        ParameterSpec('follower_sensor_range', list(default.follower_sensor_range),
                      'a follower reading at or beyond this on any axis is saturated, its '
                      'sample skipped [N, N m]', 1e-9, 1e12, lengths=(6,)),
        ParameterSpec('outlier_gate', default.outlier_gate,
                      'a sample whose whitened residual has a chi-square (6 dof) above this '
                      'is an outlier and skipped (50: p = 4.7e-9 for a good one) [1]',
                      10.0, 1e12),
        ParameterSpec('drift_window', default.drift_window,
                      'the covariance grows until the least-squares solution moved by at most '
                      'drift_sigmas of its standard deviations over this much data time back '
                      '(a transient the residuals do not show as correlated); 0: off [s]',
                      0.0, 1e3),
        ParameterSpec('drift_sigmas', default.drift_sigmas,
                      'the largest move over drift_window, in standard deviations [1]',
                      1e-6, 1e6),
        ParameterSpec('model_sensitivity', default.model_sensitivity,
                      "add to the covariance the solution's first-order move were the "
                      'accelerations differentiated over the window of filter_half_window - 1 '
                      '(a model error the residuals cannot show) [bool]'),
        ParameterSpec('publish_period', 0.1,
                      'publish /load_estimate every this much data time [s]', 1e-3, 1e3),
    ))


def settings_from_parameters(values) -> EstimatorSettings:
    """Return the core's settings from the node's parameter values (ConfigError if bad)."""
    from dualarm_control.config import ConfigError

    try:
        return _settings(values)
    except ValueError as error:
        raise ConfigError(f'load estimator parameter {error}') from error


def _settings(values) -> EstimatorSettings:
    return EstimatorSettings(
        dt=float(values['control_period']), filter_half_window=int(values['filter_half_window']),
        wrench_delay=(float(values['wrench_delay'])
                      + float(values['wrench_delay_periods']) * float(values['control_period'])),
        estimate_bias=bool(values['estimate_bias']),
        leader_noise_sigma=tuple(float(v) for v in values['leader_noise_sigma']),
        follower_noise_sigma=tuple(float(v) for v in values['follower_noise_sigma']),
        forgetting=float(values['forgetting']), min_samples=int(values['min_samples']),
        start_time=float(values['start_time']),
        max_condition=float(values['max_condition']),
        converged_mass_rel_std=float(values['converged_mass_rel_std']),
        consistency_gate=float(values['consistency_gate']),
        correlation_window=int(values['correlation_window']),
        correlation_batch=int(values['correlation_batch']),
        leader_sensor_range=tuple(float(v) for v in values['leader_sensor_range']),
        follower_sensor_range=tuple(float(v) for v in values['follower_sensor_range']),
        outlier_gate=float(values['outlier_gate']),
        drift_window=float(values['drift_window']), drift_sigmas=float(values['drift_sigmas']),
        model_sensitivity=bool(values['model_sensitivity']))
