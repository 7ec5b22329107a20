"""Leader trajectories: the paper's Section 4 profile (Eqs. 47-50), splines, Eq. 51.

Every trajectory answers ``sample(t) -> (q, qd, qdd)`` in joint space [rad, rad/s, rad/s^2],
continuous in velocity with bounded acceleration at every t (the printed paper profile only
up to its stop: :func:`check_duration`);
:func:`end_effector_motion` turns a joint sample into the end effector's position, velocity
and acceleration (Eq. 51).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_model import ArmModel
from dualarm_control.config import ConfigError, floats
from dualarm_control.excitation.design_file import Design, load_design

Vector = NDArray[np.float64]

PAPER_Q_I_DEG = (-90.0, -90.0, 0.0, 0.0, 90.0, 90.0)      # Eq. 47, initial leader pose
PAPER_Q_F_DEG = (0.0, -90.0, 90.0, 0.0, 0.0, 0.0)         # Eq. 47, approximate final pose
PAPER_QDD = (0.2, 0.0, 0.2, 0.0, -0.2, -0.2)              # Eq. 48 [rad/s^2]
# The default identification motion about q_i (PUMA 560 pair of the default cell): the
# wrist turns the load by up to 0.3 rad about three axes, the arm moves it by some 0.1 m;
# frequencies apart so that no two joints move together.
EXCITATION_AMPLITUDES = (0.1, 0.1, 0.15, 0.3, 0.3, 0.3)    # [rad]
EXCITATION_FREQUENCIES = (0.11, 0.17, 0.23, 0.29, 0.37, 0.41)   # [Hz]
EXCITATION_PHASES = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)        # [rad]


@dataclass(frozen=True)
class JointSample:
    """Desired joint motion at one time: positions, velocities, accelerations."""

    q: Vector      # [rad]
    qd: Vector     # [rad/s]
    qdd: Vector    # [rad/s^2]


PROFILES = ('decelerate', 'printed')


class PaperTrajectory:
    """Eqs. 47-50: constant joint accelerations from q_i towards the bounds q_f of Eq. 47.

    Each moving joint j starts from rest at q_i and accelerates at qdd_j (Eq. 48). The
    paper limits its position by the bounds (Eq. 47), so as printed it stops dead at q_f,j
    when it gets there: with the paper's numbers all four moving joints cover 90 deg at
    0.2 rad/s^2 and reach their bounds together at t = sqrt(2 (pi/2) / 0.2) = 3.963 s,
    moving at 0.793 rad/s. That stop is a velocity step, which no arm tracks. Two profiles:

    - ``'decelerate'`` (the cell's default path): each joint accelerates at qdd_j over the
      first half of its span and decelerates at -qdd_j over the second, arriving at rest at
      q_f,j at 2 sqrt(|span_j| / |qdd_j|) (5.605 s with the paper's numbers) and holding it:
      continuous in velocity, |acceleration| <= |qdd_j| everywhere. Up to the half-way time
      (2.802 s) it is the printed profile.
    - ``'printed'``: the paper's profile as printed, velocity step and all, for the
      Section 4 reproduction; runs must end before :attr:`stop_time`.

    Correction: Eq. 50 prints q = q0 + qd delt + qdd delt^2 / 2 with qd the velocity just
    updated by Eq. 49; with that velocity the positions run ahead by qdd t delt. The exact
    solution of constant acceleration, q = q_i + qdd t^2 / 2, is used here (and Eqs. 49-50
    with the previous velocity qd0 integrate it exactly).
    """

    def __init__(self, q_i: Sequence[float] | None = None, q_f: Sequence[float] | None = None,
                 qdd: Sequence[float] | None = None, profile: str = 'decelerate') -> None:
        """Default: the paper's q_i, q_f (Eq. 47, given in deg) and qdd (Eq. 48)."""
        self.q_i = np.deg2rad(PAPER_Q_I_DEG) if q_i is None else np.asarray(q_i, float)
        self.q_f = np.deg2rad(PAPER_Q_F_DEG) if q_f is None else np.asarray(q_f, float)
        self.qdd = np.asarray(PAPER_QDD if qdd is None else qdd, dtype=float)
        if profile not in PROFILES:
            raise ValueError(f'profile must be one of {list(PROFILES)}, got {profile!r}')
        self.profile = profile
        if not (self.q_i.shape == self.q_f.shape == self.qdd.shape):
            raise ValueError('q_i, q_f and qdd need the same length, got '
                             f'{self.q_i.shape}, {self.q_f.shape}, {self.qdd.shape}')
        span = self.q_f - self.q_i
        moving = self.qdd != 0.0
        if np.any(np.sign(span[moving]) != np.sign(self.qdd[moving])):
            raise ValueError('each moving joint must accelerate towards its bound q_f')
        rate = np.where(moving, np.abs(self.qdd), 1.0)
        # printed: the time each joint reaches its bound at full speed; decelerate: the
        # time it turns (half its span), arriving at rest at twice that
        fraction = 1.0 if profile == 'printed' else 0.5
        self._turn = np.where(moving, np.sqrt(2.0 * fraction * np.abs(span) / rate), 0.0)
        self._arrive = self._turn if profile == 'printed' else 2.0 * self._turn
        # per joint, as floats: what sample reads every step
        self._joints = tuple(zip(self.q_i.tolist(), self.q_f.tolist(), self.qdd.tolist(),
                                 self._turn.tolist(), self._arrive.tolist(), strict=True))

    @property
    def stop_time(self) -> float:
        """Return when the first moving joint is at its bound [s] (printed: the step)."""
        moving = self.qdd != 0.0
        return float(self._arrive[moving].min()) if np.any(moving) else 0.0

    @property
    def end_time(self) -> float:
        """Return when every joint is at its bound, at rest from then on [s]."""
        return float(self._arrive.max()) if self._arrive.size else 0.0

    def sample(self, t: float) -> JointSample:
        """Return the desired motion at time t [s] (t < 0: at rest at q_i)."""
        t = float(t)
        if t < 0.0:
            zero = np.zeros_like(self.q_i)
            return JointSample(self.q_i.copy(), zero, zero.copy())
        decelerate = self.profile == 'decelerate'
        q, qd, acceleration = [], [], []
        # joint by joint in floats: the same operations in the same order as on arrays
        for q_i, q_f, qdd, turn, arrive in self._joints:
            if qdd == 0.0:                            # at rest at q_i
                q.append(q_i)
                qd.append(0.0)
                acceleration.append(0.0)
            elif t < turn:                            # accelerating
                q.append(q_i + 0.5 * qdd * t * t)
                qd.append(qdd * t)
                acceleration.append(qdd)
            elif decelerate and arrive - t > 0.0:     # braking, ``left`` to the bound
                left = arrive - t
                q.append(q_f - 0.5 * qdd * left * left)
                qd.append(qdd * left)
                acceleration.append(-qdd)
            else:                                     # at the bound
                q.append(q_f)
                qd.append(0.0)
                acceleration.append(0.0)
        return JointSample(np.array(q), np.array(qd), np.array(acceleration))


class JointSpline:
    """Any joint trajectory through (t_i, q_i): a clamped cubic spline, at rest at both ends.

    Positions, velocities and accelerations are continuous (C2); before the first knot and
    after the last the arm rests there.
    """

    def __init__(self, times: Sequence[float], positions: Sequence[Sequence[float]]) -> None:
        """Fit the spline; ``positions`` is (n_knots, n_joints) [rad] at ``times`` [s]."""
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        n = self.times.shape[0]
        if n < 2 or self.positions.shape[0] != n or self.positions.ndim != 2:
            raise ValueError('a spline needs >= 2 knots and one row of positions per time, '
                             f'got times {self.times.shape}, positions {self.positions.shape}')
        h = np.diff(self.times)
        if np.any(h <= 0) or not np.all(np.isfinite(self.positions)):
            raise ValueError('spline times must increase strictly and positions be finite')
        # Second derivatives M at the knots with zero end slopes (clamped), per joint.
        system = np.zeros((n, n))
        rhs = np.zeros((n, self.positions.shape[1]))
        slopes = np.diff(self.positions, axis=0) / h[:, None]
        system[0, :2] = [2 * h[0], h[0]]
        rhs[0] = 6 * slopes[0]
        system[-1, -2:] = [h[-1], 2 * h[-1]]
        rhs[-1] = -6 * slopes[-1]
        for i in range(1, n - 1):
            system[i, i - 1:i + 2] = [h[i - 1], 2 * (h[i - 1] + h[i]), h[i]]
            rhs[i] = 6 * (slopes[i] - slopes[i - 1])
        self._second = np.linalg.solve(system, rhs)
        self._h = h

    def sample(self, t: float) -> JointSample:
        """Return the desired motion at time t [s]."""
        times, positions, second = self.times, self.positions, self._second
        zero = np.zeros(positions.shape[1])
        if t <= times[0]:
            return JointSample(positions[0].copy(), zero, zero.copy())
        if t >= times[-1]:
            return JointSample(positions[-1].copy(), zero, zero.copy())
        i = int(np.searchsorted(times, t, side='right') - 1)
        h = self._h[i]
        a, b = (times[i + 1] - t) / h, (t - times[i]) / h
        m0, m1 = second[i], second[i + 1]
        p0, p1 = positions[i], positions[i + 1]
        q = a * p0 + b * p1 + ((a ** 3 - a) * m0 + (b ** 3 - b) * m1) * h * h / 6
        qd = (p1 - p0) / h + ((1 - 3 * a * a) * m0 + (3 * b * b - 1) * m1) * h / 6
        qdd = a * m0 + b * m1
        return JointSample(q, qd, qdd)


class ExcitationTrajectory:
    """Identification motion: one sine per joint about q0, faded in and out (beyond the paper).

    q_j(t) = q0_j + a_j w(t) sin(2 pi f_j t + phi_j) for 0 <= t <= T, at rest at q0 before
    and after, with the window w = 10 s^3 - 15 s^4 + 6 s^5 of s = t / T_r over the first T_r
    seconds (and mirrored over the last), 1 between: w, w' and w'' vanish at s = 0 and w',
    w'' at s = 1, so that position, velocity and acceleration are continuous everywhere and
    zero at both ends. (A sin^2 window, used before, left the acceleration jumping by
    2 (pi / 2 T_r)^2 a_j sin(phi_j) at the ramps' ends: 1.4 rad/s^2 for the default motion.)
    Distinct, incommensurate f_j make the joints' motions independent, so
    that the wrist rotates the load about changing axes and every inertial parameter shows
    in the wrenches (Swevers et al. 1997 use sums of such harmonics).
    """

    def __init__(self, q0: Sequence[float], amplitudes: Sequence[float],
                 frequencies: Sequence[float], phases: Sequence[float] | None = None,
                 duration: float = 10.0, ramp: float = 1.0) -> None:
        """Set the motion: q0 [rad], amplitudes [rad], frequencies [Hz], phases [rad], [s]."""
        self.q0 = np.asarray(q0, dtype=float)
        n = self.q0.shape[0]
        self.amplitudes = np.asarray(amplitudes, dtype=float)
        self.frequencies = np.asarray(frequencies, dtype=float)
        self.phases = np.zeros(n) if phases is None else np.asarray(phases, dtype=float)
        for name in ('amplitudes', 'frequencies', 'phases'):
            value = getattr(self, name)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ValueError(f'excitation {name} needs {n} finite values, got {value}')
        if np.any(self.frequencies < 0):
            raise ValueError(f'excitation frequencies must be >= 0 Hz, got {self.frequencies}')
        if not (duration > 0 and 0 < ramp <= duration / 2):
            raise ValueError(f'excitation needs duration > 0 and 0 < ramp <= duration / 2, '
                             f'got {duration}, {ramp}')
        self.duration, self.ramp = float(duration), float(ramp)

    @property
    def stop_time(self) -> float:
        """Return the time the motion ends [s]."""
        return self.duration

    def _window(self, t: float) -> tuple[float, float, float]:
        """Return w, w', w'' at t."""
        ramp, end = self.ramp, self.duration
        if t <= 0.0 or t >= end:
            return 0.0, 0.0, 0.0
        sign = 1.0
        if t > end - ramp:
            t, sign = end - t, -1.0
        elif t >= ramp:
            return 1.0, 0.0, 0.0
        x = t / ramp
        return (x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x),
                sign * 30.0 * x * x * (1.0 - x) ** 2 / ramp,
                60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (ramp * ramp))

    def sample(self, t: float) -> JointSample:
        """Return the desired motion at time t [s]."""
        w, wd, wdd = self._window(t)
        omega = 2.0 * np.pi * self.frequencies
        angle = omega * t + self.phases
        sine, cosine = self.amplitudes * np.sin(angle), self.amplitudes * np.cos(angle)
        q = self.q0 + w * sine
        qd = wd * sine + w * omega * cosine
        qdd = wdd * sine + 2.0 * wd * omega * cosine - w * omega * omega * sine
        return JointSample(q, qd, qdd)


class FourierTrajectory:
    """Identification motion: a finite Fourier series per joint about q0 (Swevers et al. 1997).

    q_j(t) = q0_j + sum_k a_jk sin(k w_f t) + b_jk cos(k w_f t), k = 1..K, w_f = 2 pi f_f,
    for 0 <= t <= T (a whole number of periods 1 / f_f), at rest at q0 before and after.
    The coefficients must satisfy, per joint, the three linear conditions

        sum_k b_jk = 0,    sum_k k a_jk = 0,    sum_k k^2 b_jk = 0,

    which make the deviation, its velocity and its acceleration zero at t = 0, and so (the
    series being periodic) at every whole period: position, velocity and acceleration are
    continuous everywhere, from rest and back to it, with no window that would waste the
    first fraction of a second. Unlike :class:`ExcitationTrajectory` the coefficients are
    meant to be designed (:mod:`dualarm_control.excitation.optimiser`), not set by hand.
    """

    @classmethod
    def from_design(cls, design: Design, duration: float,
                    q0: Sequence[float] | None = None) -> FourierTrajectory:
        """Return a stored design's path over ``duration`` [s] about ``q0`` (default: its)."""
        return cls(design.q0 if q0 is None else q0, design.sine, design.cosine,
                   design.base_frequency, duration)

    def __init__(self, q0: Sequence[float], sine: Sequence[Sequence[float]],
                 cosine: Sequence[Sequence[float]], base_frequency: float,
                 duration: float, tolerance: float = 1e-9) -> None:
        """Set q0 [rad], the (n, K) coefficients a, b [rad], f_f [Hz], T [s].

        :raises ValueError: shapes that disagree, a start not at rest (beyond ``tolerance``
            [rad, rad/s, rad/s^2]) or a duration that is not a whole number of periods.
        """
        self.q0 = np.asarray(q0, dtype=float)
        self.sine = np.asarray(sine, dtype=float)
        self.cosine = np.asarray(cosine, dtype=float)
        n = self.q0.shape[0]
        if (self.sine.ndim != 2 or self.sine.shape[0] != n or self.sine.shape[1] < 1
                or self.cosine.shape != self.sine.shape):
            raise ValueError(f'fourier coefficients need ({n}, K) sine and cosine arrays, '
                             f'got {self.sine.shape} and {self.cosine.shape}')
        if not (np.all(np.isfinite(self.sine)) and np.all(np.isfinite(self.cosine))):
            raise ValueError('fourier coefficients must be finite')
        if not (np.isfinite(base_frequency) and base_frequency > 0):
            raise ValueError(f'fourier base frequency must be > 0 Hz, got {base_frequency}')
        self.base_frequency = float(base_frequency)
        periods = float(duration) * self.base_frequency
        if not (periods >= 1.0 - 1e-9 and abs(periods - round(periods)) < 1e-6):
            raise ValueError(f'fourier duration must be a whole number (>= 1) of periods '
                             f'1 / f_f = {1.0 / self.base_frequency:g} s, got {duration}')
        self.duration = round(periods) / self.base_frequency
        residual = rest_residual(self.sine, self.cosine, self.base_frequency)
        if residual > tolerance:
            raise ValueError('fourier coefficients must start at rest (sum b = 0, '
                             f'sum k a = 0, sum k^2 b = 0 per joint): off by {residual:.3g}')
        self._harmonics = np.arange(1, self.sine.shape[1] + 1, dtype=float)

    @property
    def stop_time(self) -> float:
        """Return the time the motion ends [s]."""
        return self.duration

    def sample(self, t: float) -> JointSample:
        """Return the desired motion at time t [s]."""
        t = float(t)
        if t <= 0.0 or t >= self.duration:
            zero = np.zeros_like(self.q0)
            return JointSample(self.q0.copy(), zero, zero.copy())
        omega = 2.0 * np.pi * self.base_frequency * self._harmonics      # (K,)
        sin, cos = np.sin(omega * t), np.cos(omega * t)
        a, b = self.sine, self.cosine
        q = self.q0 + a @ sin + b @ cos
        qd = a @ (omega * cos) - b @ (omega * sin)
        qdd = -(a @ (omega * omega * sin) + b @ (omega * omega * cos))
        return JointSample(q, qd, qdd)


def rest_residual(sine: NDArray[np.float64], cosine: NDArray[np.float64],
                  base_frequency: float) -> float:
    """Return the largest |deviation|, |velocity|, |acceleration| of a series at t = 0.

    [rad, rad/s, rad/s^2]: sum_k b_jk, w_f sum_k k a_jk and w_f^2 sum_k k^2 b_jk.
    """
    k = np.arange(1, np.shape(sine)[1] + 1, dtype=float)
    omega = 2.0 * np.pi * base_frequency
    return float(max(np.abs(np.sum(cosine, axis=1)).max(),
                     np.abs(omega * (np.asarray(sine) @ k)).max(),
                     np.abs(omega * omega * (np.asarray(cosine) @ (k * k))).max()))


class TrajectorySequence:
    """One trajectory after another: each from its start time on, in its own time."""

    def __init__(self, parts: Sequence[tuple[float, object]]) -> None:
        """Take (start time [s], trajectory) pairs in increasing start time."""
        starts = [start for start, _ in parts]
        if not parts or starts != sorted(starts):
            raise ValueError(f'a sequence needs parts in increasing start time, got {starts}')
        self.parts = list(parts)

    def sample(self, t: float) -> JointSample:
        """Return the desired motion of the part that is on at t [s]."""
        start, part = self.parts[0]
        for candidate in self.parts:
            if t >= candidate[0]:
                start, part = candidate
        return part.sample(t - start)


def end_effector_motion(arm: ArmModel, sample: JointSample,
                        frame: str | None = None) -> tuple[Vector, Vector, Vector]:
    """Eq. 51: the end effector's position x, velocity xdot, acceleration xddot (world).

    The paper writes R06 xdot = J qd and R06 xddot = Jdot qd + J qdd with J in frame 6;
    here J is the world-aligned frame Jacobian, so no rotation is needed:
    xdot = J qd, xddot = Jdot qd + J qdd (the classical acceleration of the frame origin).
    Each return is (6,): [position (3) [m], rotation vector log3(R) (3) [rad]] for x,
    [v; w] for xdot, [a; dw] for xddot.
    """
    placement = arm.placement(sample.q, frame)
    x = np.concatenate([placement.translation, pin.log3(placement.rotation)])
    return (x, arm.frame_velocity(sample.q, sample.qd, frame),
            arm.frame_acceleration(sample.q, sample.qd, sample.qdd, frame))


def _paper(values, q_i: Vector, profile: str = 'decelerate') -> PaperTrajectory:
    return PaperTrajectory(q_i, floats(values['q_f']), floats(values['qdd']), profile)


def _fourier(values, q_i: Vector) -> FourierTrajectory:
    """Build the fourier kind: the given coefficients, or the package's stored design."""
    sine, cosine = floats(values['fourier_sine']), floats(values['fourier_cosine'])
    frequency, duration = float(values['fourier_base_frequency']), float(
        values['fourier_duration'])
    if not sine and not cosine:
        design = load_design()
        if frequency not in (0.0, design.base_frequency):
            raise ValueError(f'fourier_base_frequency {frequency} with the stored design, '
                             f'made for {design.base_frequency} Hz: give 0 or coefficients')
        return FourierTrajectory.from_design(design, duration, q_i)
    n = q_i.size
    if len(sine) != len(cosine) or len(sine) % n or not sine:
        raise ValueError(f'fourier_sine and fourier_cosine need K x {n} values each (K >= 1), '
                         f'got {len(sine)} and {len(cosine)}')
    if frequency <= 0.0:
        raise ValueError('fourier_base_frequency must be > 0 Hz with coefficients given')
    return FourierTrajectory(q_i, np.reshape(sine, (n, -1)), np.reshape(cosine, (n, -1)),
                             frequency, duration)


def check_duration(trajectory, start: float, duration: float) -> None:
    """Refuse a run that would take the printed paper profile past its velocity step.

    :param start: when the trajectory starts [s]; :param duration: the run's length [s].
    :raises ConfigError: naming the step's time and the way out.
    """
    if getattr(trajectory, 'profile', None) != 'printed':
        return
    step = start + trajectory.stop_time
    if duration > step:
        raise ConfigError(
            f'trajectory paper_printed stops dead at its bounds at {step:.3f} s (a velocity '
            f'step no arm tracks) and the run is {duration:g} s long: end it by then, or use '
            "trajectory 'paper', which decelerates into the bounds and holds")


def check_joint_limits(trajectory, start: float, duration: float, lower, upper,
                       step: float = 0.01) -> None:
    """Refuse a run whose reference leaves the arm's joint position limits.

    The plant's protective stop would stop the arms there (dualarm_sim/safety.py); this
    says so before the run, from the reference sampled every ``step`` [s] (what passes a
    limit between two samples only is left to the stop, which watches every state).

    :param start: when the trajectory starts [s]; :param duration: the run's length [s];
    :param lower, upper: the joints' limits [rad].
    :raises ConfigError: naming the joint, the time, the value and its limits.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    for t in np.arange(0.0, duration + 0.5 * step, step):
        q = trajectory.sample(max(t - start, 0.0)).q
        outside = np.flatnonzero((q < lower) | (q > upper))
        if outside.size:
            j = int(outside[0])
            raise ConfigError(
                f"the leader's reference takes joint {j + 1} to {np.degrees(q[j]):.2f} deg at "
                f'{t:.3f} s, outside its limits [{np.degrees(lower[j]):.1f}, '
                f'{np.degrees(upper[j]):.1f}] deg: the protective stop would stop the arms '
                'there; keep the path inside (its amplitudes, q_i, q_f)')


def check_leader_path(trajectory, start: float, duration: float,
                      position_limits: tuple[Vector, Vector] | None) -> None:
    """Refuse a run the leader's path cannot make safely, as the starter and the twin do.

    The printed profile past its velocity step (:func:`check_duration`), and, given the
    leader's (lower, upper) joint limits (None: the plant's joint-limit stop is off), a
    reference outside them (:func:`check_joint_limits`).
    """
    check_duration(trajectory, start, duration)
    if position_limits is not None:
        check_joint_limits(trajectory, start, duration, *position_limits)


def trajectory_from_parameters(values):
    """Build the leader's trajectory from its parameters (see LEADER_PARAMETERS)."""
    kind = values['trajectory']
    q_i = np.asarray(floats(values['q_i']))
    try:
        if kind == 'paper':
            return _paper(values, q_i)
        if kind == 'paper_printed':
            return _paper(values, q_i, 'printed')
        if kind in ('excitation', 'excitation_then_paper'):
            excitation = ExcitationTrajectory(
                q_i, floats(values['excitation_amplitudes']),
                floats(values['excitation_frequencies']), floats(values['excitation_phases']),
                float(values['excitation_duration']), float(values['excitation_ramp']))
            if kind == 'excitation':
                return excitation
            return TrajectorySequence([(0.0, excitation),
                                       (excitation.stop_time, _paper(values, q_i))])
        if kind == 'fourier':
            return _fourier(values, q_i)
        if kind == 'hold':
            return JointSpline([0.0, 1.0], [q_i, q_i])
        times = floats(values['spline_times'])
        flat = np.asarray(floats(values['spline_positions']))
        if len(times) < 2 or flat.size != len(times) * q_i.size:
            raise ValueError(f'spline_positions needs {len(times)} x {q_i.size} values, got '
                             f'{flat.size}')
        return JointSpline(times, flat.reshape(len(times), q_i.size))
    except ValueError as error:
        raise ConfigError(f'trajectory {kind!r}: {error}') from error
