"""Model of a six-axis wrist force/torque sensor: low-pass, noise, bias."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Vector6 = NDArray[np.float64]
Recorded = tuple['SensorSteps', int]   # a step kept by a SensorBank: its block and row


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


class SensorBank:
    """Several F/T sensors read together: each turns its true wrench into a reading.

    Sensor i reads channels 6 i to 6 i + 6 of one (6 n,) wrench, as y = lowpass(true +
    noise) + bias. The noise enters before the filter, as in a sensor whose electronics
    filter their own noisy strain-gauge signal; the filter is the exact discretisation of
    1 / (tau s + 1) for a signal held over each step,
    y_k = y_{k-1} + (1 - exp(-dt / tau)) (x_k - y_{k-1}); the first reading after a
    :meth:`reset` without a wrench starts it (y_0 = x_0).

    Each step's true wrench is recorded (:meth:`record`) and read when asked
    (:meth:`reading`): the filters run over the steps recorded since, in order, so the
    readings are those of a sensor read at every step. The noise of a step is drawn from
    ``rng`` in the sensors' order, 6 values for each noisy sensor: the draws of one bank
    are those of its sensors measured one after the other. Steps are kept in blocks of
    ``block`` steps, whose noise is drawn at once when the block's first step is recorded
    (the same numbers in the same order): ``block`` > 1 is for an ``rng`` that nothing
    else draws from, which would see it advanced ahead of the steps.
    """

    def __init__(self, specs: Sequence[SensorSpec], dt: float, rng: np.random.Generator,
                 block: int = 1) -> None:
        """Precompute the per-step constants of the sensors ``specs``, in channel order."""
        if block < 1:
            raise ValueError(f'block must be >= 1 steps, got {block!r}')
        self.specs, self.dt, self.rng, self.block = tuple(specs), dt, rng, block
        self._channels = 6 * len(self.specs)
        sigma = np.concatenate([np.asarray(spec.noise_sigma, dtype=float)
                                for spec in self.specs])
        alpha = np.concatenate([np.full(6, 1.0 - np.exp(-2.0 * np.pi * spec.cutoff_hz * dt)
                                        if spec.cutoff_hz > 0.0 else 1.0)
                                for spec in self.specs])
        self.bias = np.concatenate([np.asarray(spec.bias, dtype=float)
                                    for spec in self.specs])
        noisy = np.concatenate([np.full(6, bool(np.any(np.asarray(spec.noise_sigma) > 0)))
                                for spec in self.specs])
        # the noisy channels (None: all), their sigma; the filtered channels' alpha (1 for
        # the others), whether any is, and the unfiltered channels (None: none)
        self._noisy = None if noisy.all() else np.flatnonzero(noisy)
        self._sigma = sigma[noisy]
        self._alpha = alpha
        self._filtered = bool(np.any(alpha != 1.0))
        self._unfiltered = np.flatnonzero(alpha == 1.0) if self._filtered else None
        if self._unfiltered is not None and not len(self._unfiltered):
            self._unfiltered = None
        self._state: Vector | None = None     # the filters' output at the last step run
        self._steps: SensorSteps | None = None     # the block being filled
        self._row = block

    def reset(self, true_wrench: Vector | None = None) -> None:
        """Start the filters at ``true_wrench`` (6 n,) (or empty: the next step sets them)."""
        if self._steps is not None:
            self._run(self._steps, self._row)
        self._state = (None if true_wrench is None
                       else np.array(true_wrench, dtype=float).reshape(self._channels))

    def record(self, true_wrench: Vector) -> Recorded:
        """Record a step's true wrench (6 n,), copied; return where it is kept, for reading."""
        row = self._row
        if row == self.block:
            if self._steps is not None:
                self._run(self._steps, row)
            self._steps = SensorSteps(self.block, self._channels, self.rng.standard_normal(
                (self.block, len(self._sigma))) * self._sigma if len(self._sigma) else None)
            row = 0
        steps = self._steps
        steps.true[row] = true_wrench
        self._row = row + 1
        return steps, row

    def reading(self, where: Recorded) -> Vector:
        """Return the readings (6 n,) [N, N m] of the step recorded at ``where``."""
        steps, row = where
        if row >= steps.done:
            self._run(steps, row + 1)
        return steps.output[row] + self.bias

    def true_wrench(self, where: Recorded) -> Vector:
        """Return the true wrench (6 n,) [N, N m] recorded at ``where`` (kept, not a copy)."""
        return where[0].true[where[1]]

    def measure(self, true_wrench: Vector) -> Vector:
        """Return the readings (6 n,) [N, N m] of ``true_wrench`` (6 n,); one call per step."""
        return self.reading(self.record(true_wrench))

    def _run(self, steps: SensorSteps, end: int) -> None:
        """Run the noise and the filters over the recorded steps of ``steps`` up to ``end``."""
        start = steps.done
        if end <= start:
            return
        steps.done = end
        rows = steps.output[start:end]
        if steps.noise is None:
            rows[:] = steps.true[start:end]
        elif self._noisy is None:
            np.add(steps.true[start:end], steps.noise[start:end], out=rows)
        else:
            rows[:] = steps.true[start:end]
            rows[:, self._noisy] += steps.noise[start:end]
        if not self._filtered:
            self._state = rows[-1]
            return
        kept = None if self._unfiltered is None else rows[:, self._unfiltered].copy()
        state, alpha = self._state, self._alpha
        for x in rows:                     # x = state + alpha (x - state), in place
            if state is not None:
                x -= state
                x *= alpha
                x += state
            state = x
        if kept is not None:
            rows[:, self._unfiltered] = kept
        self._state = state


class SensorSteps:
    """A block of a bank's steps: true wrenches, their noise, and the filters' outputs."""

    __slots__ = ('true', 'noise', 'output', 'done')

    def __init__(self, steps: int, channels: int, noise: Vector | None) -> None:
        """``noise``: (steps, noisy channels), already scaled by each channel's sigma."""
        self.true = np.empty((steps, channels))
        self.noise = noise
        self.output = np.empty((steps, channels))    # rows before ``done`` are computed
        self.done = 0


class ForceTorqueSensor:
    """One F/T sensor: a :class:`SensorBank` of one, drawing its noise at each reading."""

    def __init__(self, spec: SensorSpec, dt: float, rng: np.random.Generator) -> None:
        """Precompute the per-step constants."""
        self.spec, self.dt, self.rng = spec, dt, rng
        self._bank = SensorBank((spec,), dt, rng)

    def reset(self, true_wrench: Vector6 | None = None) -> None:
        """Start the filter at ``true_wrench`` (or empty: the first reading sets it)."""
        self._bank.reset(true_wrench)

    def measure(self, true_wrench: Vector6) -> Vector6:
        """Return the sensor's reading of ``true_wrench`` (6,) [N, N m]; one call per step."""
        return self._bank.measure(true_wrench)
