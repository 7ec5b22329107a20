"""The seed paper's Section 4 computation, as written (no closed-loop physics).

The leader follows Eqs. 47-50 (Fig. 8); B1 is its Newton-Euler dynamics with gravity
neglected (Fig. 8 f); an 8 kg load gives F0 = m xddot (Eq. 52), split into F1, F2 by the
minimum-norm inverse of Eq. 53 with W of Eqs. 54-55 (Fig. 10 a-c); the leader's torque is
T1 = B1 - J1^T F1 (Eq. 31, Fig. 10 d). Where joint 6 passes its 3 N m, the compensation of
Eqs. 25, 42-46 changes it to T1' = T1 + dT1 (Eq. 41) and the forces to F1' = F1 - dF1,
F2' = F2 + dF1 (Eqs. 28-29, Fig. 11).

Choices where the paper is silent (also in docs/strategies.md):

- Eq. 48's accelerations are in rad/s^2 (in deg/s^2 the 90 deg moves would take 30 s and
  no joint would come near 3 N m); Eq. 50's velocity is the previous step's (see
  trajectory.PaperTrajectory); delt = 1 ms.
- B1 is rigid-body Newton-Euler of the AKB PUMA 560 without the drives' armature (Luh,
  Walker & Paul's formulation has none).
- F0 = m xddot is applied to all six components of the end effector's acceleration
  [a; alpha], as printed (the rotational part then has units of kg rad/s^2).
- S1, S2 are Eq. 55's numbers (the paper gives no unit; they are used as metres).
- The internal force is plotted as (F1 - F2) / 2 (the minimum-norm split of Eq. 53 is
  not symmetric, since S1 != S2).
- The position error eps needs a model the paper does not give: here the leader's joint
  error e obeys e'' + 2 w e' + w^2 e = D1^-1 (T1_required - T1_applied) (its PD at
  w = 60 rad/s against the torque it lacks at the limit), and eps = |J1_v e|. The
  compensation of Eq. 25 uses kp = 2e4 N/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm_control.arm_description import load_puma560
from dualarm_control.compensation import ForceCompensation
from dualarm_control.position_control import DELTA_PAPER
from dualarm_control.trajectory import PaperTrajectory, end_effector_motion

Array = NDArray[np.float64]

S1 = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])     # Eq. 55
S2 = np.array([[0.0, 0.0, 4.0], [0.0, 0.0, 0.0], [-4.0, 0.0, 0.0]])


def distribution_matrix() -> Array:
    """Eq. 54: W = [[I3, 0, I3, 0], [S1, I3, S2, I3]] (6 x 12), with Eq. 55's S1, S2."""
    eye, zero = np.eye(3), np.zeros((3, 3))
    return np.block([[eye, zero, eye, zero], [S1, eye, S2, eye]])


@dataclass
class Section4Result:
    """Every curve of Figs. 8, 10 and 11, sampled at ``time``."""

    time: Array            # (n,) [s]
    q: Array               # (n, 6) [rad]          Fig. 8 d
    qd: Array              # (n, 6) [rad/s]        Fig. 8 e
    x: Array               # (n, 3) [m]            Fig. 8 a
    xd: Array              # (n, 6) [m/s, rad/s]   Fig. 8 b
    xdd: Array             # (n, 6)                Fig. 8 c
    b1: Array              # (n, 6) [N m]          Fig. 8 f
    f1: Array              # (n, 6) before          Fig. 10 a
    f2: Array              # (n, 6)                Fig. 10 b
    internal: Array        # (n, 6)                Fig. 10 c
    t1: Array              # (n, 6) [N m]          Fig. 10 d
    f1_after: Array        # Fig. 11 b
    f2_after: Array        # Fig. 11 a
    internal_after: Array  # Fig. 11 c
    t1_after: Array        # Fig. 11 d (applied, after the clamp)
    t1_after_required: Array
    eps_before: Array      # (n,) [m]
    eps_after: Array
    active: Array          # (n,) bool
    limits: Array          # (6,) [N m]
    delta: float
    dt: float


def _error_step(e: Array, ed: Array, deficit_acceleration: Array, omega: float,
                dt: float) -> tuple[Array, Array]:
    edd = deficit_acceleration - 2.0 * omega * ed - omega ** 2 * e
    ed = ed + edd * dt
    return e + ed * dt, ed


def compute(mass: float = 8.0, duration: float = 3.9, dt: float = 1e-3,
            joint6_limit: float = 3.0, kp: float = 2.0e4, omega: float = 60.0) -> Section4Result:
    """Run the Section 4 computation before and after compensation."""
    arm = load_puma560('leader_', armature=np.zeros(6), gravity=np.zeros(3))
    limits = arm.torque_limits.copy()
    limits[5] = joint6_limit
    trajectory = PaperTrajectory(profile='printed')
    w = distribution_matrix()
    w_pinv = np.linalg.pinv(w)
    law = ForceCompensation(DELTA_PAPER, kp=kp, damping=0.01)
    n = int(round(duration / dt))
    rows: dict[str, list] = {k: [] for k in (
        'q', 'qd', 'x', 'xd', 'xdd', 'b1', 'f1', 'f2', 't1', 'f1a', 'f2a', 't1a', 't1ar',
        'eb', 'ea', 'act')}
    e_before = np.zeros(6)
    ed_before = np.zeros(6)
    e_after = np.zeros(6)
    ed_after = np.zeros(6)
    for k in range(n):
        sample = trajectory.sample(k * dt)
        x, xd, xdd = end_effector_motion(arm, sample)
        b1 = arm.inverse_dynamics(sample.q, sample.qd, sample.qdd)          # Fig. 8 f
        f0 = mass * xdd                                                       # Eq. 52
        f12 = w_pinv @ f0                                                     # Eq. 53
        f1, f2 = f12[:6], f12[6:]
        jacobian = arm.jacobian(sample.q)
        t1 = b1 - jacobian.T @ f1                                             # Eq. 31
        mass_matrix = arm.mass_matrix(sample.q)
        # before: the clamp makes the error grow
        applied = np.clip(t1, -limits, limits)
        e_before, ed_before = _error_step(
            e_before, ed_before, np.linalg.solve(mass_matrix, applied - t1), omega, dt)
        eps_before = float(np.linalg.norm(jacobian[:3] @ e_before))
        # after: Eqs. 25, 39, 42-46 from the error so far; F2 = the follower's share
        error = -jacobian[:3] @ e_after
        result = law.update(jacobian, error, np.abs(t1) >= limits, b1, -f2,
                            xdd, xd, np.zeros(3))
        t1_after = t1 + result.torque_correction                            # Eq. 41
        d_f1 = -result.follower_wrench                                        # Eq. 26
        applied_after = np.clip(t1_after, -limits, limits)
        e_after, ed_after = _error_step(
            e_after, ed_after, np.linalg.solve(mass_matrix, applied_after - t1_after),
            omega, dt)
        for key, value in (('q', sample.q), ('qd', sample.qd), ('x', x[:3]), ('xd', xd),
                           ('xdd', xdd), ('b1', b1), ('f1', f1), ('f2', f2), ('t1', t1),
                           ('f1a', f1 - d_f1), ('f2a', f2 + d_f1), ('t1a', applied_after),
                           ('t1ar', t1_after), ('eb', eps_before),
                           ('ea', float(np.linalg.norm(jacobian[:3] @ e_after))),
                           ('act', result.active)):
            rows[key].append(value)
    a = {k: np.array(v) for k, v in rows.items()}
    return Section4Result(
        time=np.arange(n) * dt, q=a['q'], qd=a['qd'], x=a['x'], xd=a['xd'], xdd=a['xdd'],
        b1=a['b1'], f1=a['f1'], f2=a['f2'], internal=(a['f1'] - a['f2']) / 2, t1=a['t1'],
        f1_after=a['f1a'], f2_after=a['f2a'], internal_after=(a['f1a'] - a['f2a']) / 2,
        t1_after=a['t1a'], t1_after_required=a['t1ar'], eps_before=a['eb'],
        eps_after=a['ea'], active=a['act'].astype(bool), limits=limits, delta=DELTA_PAPER,
        dt=dt)


def summary(result: Section4Result) -> dict[str, float]:
    """Return the figures of summary.json (see scripts/reproduce_paper.py)."""
    return {
        'joint6_torque_max_before_Nm': float(np.abs(result.t1[:, 5]).max()),
        'joint6_torque_max_after_Nm': float(np.abs(result.t1_after_required[:, 5]).max()),
        'torque_over_limit_max_before': float((np.abs(result.t1) / result.limits).max()),
        'torque_over_limit_max_after': float(
            (np.abs(result.t1_after_required) / result.limits).max()),
        'position_error_max_before_m': float(result.eps_before.max()),
        'position_error_max_after_m': float(result.eps_after.max()),
        'delta_m': float(result.delta),
        'compensation_active_s': float(result.active.sum() * result.dt),
    }
