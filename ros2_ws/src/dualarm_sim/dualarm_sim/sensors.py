"""Model of a six-axis wrist force/torque sensor: low-pass, noise, bias."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vector6 = NDArray[np.float64]


@dataclass(frozen=True)
class SensorSpec:
    """Imperfections of one F/T sensor; all per axis in [fx, fy, fz, tx, ty, tz] order.

    :ivar noise_sigma: standard deviation of white noise [N, N m].
    :ivar bias: constant offset [N, N m] (what a sensor zeroed elsewhere reads).
    :ivar cutoff_hz: -3 dB frequency of a first-order low-pass [Hz]; 0 or less: none.
    """

    noise_sigma: tuple[float, ...] = (0.0,) * 6
    bias: tuple[float, ...] = (0.0,) * 6
    cutoff_hz: float = 0.0

    def __post_init__(self) -> None:
        """Check shapes and signs, so that a wrong parameter is named at start."""
        for name in ('noise_sigma', 'bias'):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (6,) or not np.all(np.isfinite(value)):
                raise ValueError(f'{name} needs 6 finite values, got {getattr(self, name)!r}')
        if np.any(np.asarray(self.noise_sigma) < 0):
            raise ValueError(f'noise_sigma must be >= 0, got {self.noise_sigma!r}')
        if not np.isfinite(self.cutoff_hz):
            raise ValueError(f'cutoff_hz must be finite, got {self.cutoff_hz!r}')


@dataclass
class ForceTorqueSensor:
    """Turn the true wrench into a reading: y = lowpass(true + noise) + bias.

    The noise enters before the filter, as in a sensor whose electronics filter their own
    noisy strain-gauge signal; the filter is the exact discretisation of 1 / (tau s + 1) for
    a signal held over each step, y_k = y_{k-1} + (1 - exp(-dt / tau)) (x_k - y_{k-1}).
    """

    spec: SensorSpec
    dt: float
    rng: np.random.Generator
    _state: Vector6 | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        """Precompute the per-step constants."""
        self._sigma = np.asarray(self.spec.noise_sigma, dtype=float)
        self._noisy = bool(np.any(self._sigma > 0))
        self._bias = np.asarray(self.spec.bias, dtype=float)
        self._alpha = (1.0 - np.exp(-2.0 * np.pi * self.spec.cutoff_hz * self.dt)
                       if self.spec.cutoff_hz > 0.0 else 1.0)

    def reset(self, true_wrench: Vector6 | None = None) -> None:
        """Start the filter at ``true_wrench`` (or empty: the first reading sets it)."""
        self._state = None if true_wrench is None else np.array(true_wrench, dtype=float)

    def measure(self, true_wrench: Vector6) -> Vector6:
        """Return the sensor's reading of ``true_wrench`` (6,) [N, N m]; one call per step."""
        noisy = (true_wrench + self.rng.standard_normal(6) * self._sigma if self._noisy
                 else true_wrench)
        if self._state is None or self._alpha == 1.0:
            self._state = np.array(noisy, dtype=float)
        else:
            self._state = self._state + self._alpha * (noisy - self._state)
        return self._state + self._bias
