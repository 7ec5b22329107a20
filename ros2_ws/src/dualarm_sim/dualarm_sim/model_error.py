"""Model error: an arm whose links differ from the URDF its controllers use.

Each moving link (a joint's body, with the fixed links pinocchio merged into it) gets
independent factors 1 + U(-s, s), drawn in this order per joint: its mass (one), its centre
of mass (one per axis of the joint frame), its rotational inertia about the centre of mass
(one). For 0 <= s < 1 every factor is positive, so the result stays a rigid body:

- mass m f_m > 0;
- the centre of mass c scaled per axis moves the body and changes nothing of its shape
  (pinocchio keeps the inertia about the centre of mass apart from c); per axis rather than
  one factor per link, because a real centre of mass is off in a direction as well as in
  length (a component that is zero stays zero: the error is a factor, not an offset);
- the inertia about the centre of mass times one factor f_I > 0 keeps its principal axes,
  and it stays positive semi-definite and within the triangle inequality (each moment at
  most the sum of the other two), which are both homogeneous. One factor per principal
  moment would break it for a body on its boundary (a flat disk, I1 + I2 = I3).

A URDF body that is no rigid body (the PUMA 560's link 1: mass 0, inertia diag(0, 0, 0.35),
the only part of it the dynamics sees) is first made one where the dynamics cannot see the
difference, then scaled (:func:`physical_body`). The armature (the drives' rotors) is the
drive data's, not a link's: it is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dualarm_control.arm_model import ArmModel

Vector3 = NDArray[np.float64]

DRAWS_PER_LINK = 5          # mass, centre of mass x, y, z, inertia
COMPLETION_MASS = 1.0       # [kg] given to a massless link on a fixed axis (it cannot tell)
PHYSICAL_TOLERANCE = 1e-12  # relative to the trace: rounding on a body at its boundary


@dataclass(frozen=True)
class LinkFactors:
    """The factors one link was scaled by [1], and whether its URDF body was completed."""

    joint: str                          # the joint that moves the link (prefixed name)
    mass: float
    com: tuple[float, float, float]     # per axis of the joint frame
    inertia: float                      # the rotational inertia about the centre of mass
    completed: bool                     # made a rigid body first (physical_body)


@dataclass(frozen=True)
class ArmModelError:
    """What one arm's model error was: its spread [1] and each link's factors, joint order."""

    spread: float
    links: tuple[LinkFactors, ...]


def apply_model_error(arm: ArmModel, spread: float, rng: np.random.Generator
                      ) -> ArmModelError:
    """Scale each moving link of ``arm.model`` by factors 1 + U(-spread, spread), in place.

    Draws :data:`DRAWS_PER_LINK` values from ``rng`` per joint, joint by joint (mass, centre
    of mass x, y, z, inertia), so one generator passed over the arms in a fixed order gives
    the same models every time. ``spread`` 0 leaves the model as it is (no draw).

    :param spread: s in [0, 1) [1].
    :raises ValueError: when ``spread`` is outside [0, 1), or a link is no rigid body and
        cannot be made one unseen (:func:`physical_body`).
    """
    if not (0.0 <= spread < 1.0):
        raise ValueError(f'model error spread must be in [0, 1), got {spread!r}')
    model = arm.model
    if spread == 0.0:
        return ArmModelError(0.0, tuple(
            LinkFactors(model.names[j], 1.0, (1.0, 1.0, 1.0), 1.0, False)
            for j in range(1, model.njoints)))
    links = []
    for joint_id in range(1, model.njoints):
        factors = 1.0 + rng.uniform(-spread, spread, DRAWS_PER_LINK)
        body, completed = physical_body(model, joint_id)
        scaled = pin.Inertia(body.mass * factors[0], np.asarray(body.lever) * factors[1:4],
                             np.asarray(body.inertia) * factors[4])
        reason = rigid_body_violation(scaled)
        if reason is not None:      # cannot happen for factors > 0: a guard, not a branch
            raise AssertionError(f'{model.names[joint_id]}: scaled body {reason}')
        model.inertias[joint_id] = scaled
        links.append(LinkFactors(model.names[joint_id], float(factors[0]),
                                 tuple(float(f) for f in factors[1:4]), float(factors[4]),
                                 completed))
    return ArmModelError(float(spread), tuple(links))


def rigid_body_violation(body: pin.Inertia) -> str | None:
    """Return why ``body`` is no rigid body, None when it is one.

    A rigid body: mass > 0 and an inertia about its centre of mass that is symmetric,
    positive semi-definite and within the triangle inequality (each principal moment at
    most the sum of the other two), to :data:`PHYSICAL_TOLERANCE` of its trace.
    """
    mass, inertia = float(body.mass), np.asarray(body.inertia)
    if not (np.isfinite(mass) and mass > 0):
        return f'has mass {mass!r} kg (not > 0)'
    if not (np.all(np.isfinite(inertia)) and np.allclose(inertia, inertia.T, rtol=0,
                                                           atol=1e-15)):
        return f'has an inertia that is not a finite symmetric matrix: {inertia.tolist()}'
    moments = np.linalg.eigvalsh(inertia)
    tolerance = PHYSICAL_TOLERANCE * max(float(np.trace(inertia)), 1e-300)
    if moments[0] < -tolerance:
        return f'has principal moments {moments.tolist()} (one < 0)'
    if moments[2] > moments[0] + moments[1] + tolerance:
        return f'has principal moments {moments.tolist()} (breaking the triangle inequality)'
    return None


def physical_body(model: pin.Model, joint_id: int) -> tuple[pin.Inertia, bool]:
    """Return the body of ``joint_id`` as a rigid body with the same dynamics in ``model``.

    A rigid body is returned as it is (False). One that is not (mass 0, or moments
    breaking the triangle inequality) can be completed unseen only when it turns about a
    fixed axis a through its joint origin (a revolute joint on the fixed base): the
    dynamics sees then only a^T I_O a about that origin and the moment of its weight
    about a. The completion (True) adds second moment k a a^T along the axis (a rod on the
    axis: inertia k (1 - a a^T), none about a; k as small as makes it physical) and, when
    the body has no mass, :data:`COMPLETION_MASS` at the joint origin (on the axis: no
    moment of its weight, no inertia about a). The PUMA 560's link 1, diag(0, 0, 0.35)
    about z, becomes a flat disk of 1 kg: diag(0.175, 0.175, 0.35).

    :raises ValueError: for a body that is not rigid and not on a fixed axis.
    """
    body = model.inertias[joint_id]
    reason = rigid_body_violation(body)
    if reason is None:
        return body.copy(), False
    axis = _fixed_axis(model, joint_id)
    if axis is None:
        raise ValueError(f'{model.names[joint_id]}: the URDF body {reason} and, not turning '
                         'about a fixed axis, cannot be made a rigid body without changing '
                         "the arm's dynamics: give it a physical inertia in its URDF")
    mass, lever = float(body.mass), np.asarray(body.lever, dtype=float)
    if not mass > 0:
        mass, lever = COMPLETION_MASS, np.zeros(3)   # a massless body's lever means nothing
    inertia = np.asarray(body.inertia, dtype=float)
    inertia = inertia + _rod_moment(inertia, axis) * (np.eye(3) - np.outer(axis, axis))
    completed = pin.Inertia(mass, lever, inertia)
    reason = rigid_body_violation(completed)
    if reason is not None:
        raise ValueError(f'{model.names[joint_id]}: the URDF body cannot be made a rigid body '
                         f'unseen: completed, it still {reason}')
    return completed, True


def _fixed_axis(model: pin.Model, joint_id: int) -> Vector3 | None:
    """Return the unit axis of a revolute joint on the fixed base, in its frame; else None."""
    if model.parents[joint_id] != 0 or model.joints[joint_id].nv != 1:
        return None
    joint = model.joints[joint_id]
    data = joint.createData()
    joint.calc(data, pin.neutral(model)[joint.idx_q:joint.idx_q + joint.nq])
    subspace = np.asarray(data.S).reshape(6)        # [linear; angular]
    linear, angular = subspace[:3], subspace[3:]
    norm = float(np.linalg.norm(angular))
    if norm < 1e-12 or np.linalg.norm(linear) > 1e-12 * norm:
        return None                                  # prismatic, or an axis off the origin
    return angular / norm


def _rod_moment(inertia: NDArray[np.float64], axis: Vector3) -> float:
    """Return the least k >= 0 that makes inertia + k (1 - a a^T) obey the triangle inequality.

    With the second moment S = tr(I)/2 1 - I (a body's density >= 0 iff S >= 0), adding
    k (1 - a a^T) to I adds k a a^T to S. In a basis (the plane normal to a, then a),
    S = [[A, b], [b^T, d]] is >= 0 iff A >= 0 and d + k >= b^T A^+ b; A itself is not moved
    (an A < 0 is left to the caller's check).
    """
    second = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    basis = np.linalg.svd(axis.reshape(1, 3))[2]    # rows: a, then the plane normal to a
    plane, along = basis[1:], basis[0]
    a_block = plane @ second @ plane.T
    b = plane @ second @ along
    d = along @ second @ along
    return max(0.0, float(b @ np.linalg.pinv(a_block) @ b - d))


__all__ = ['COMPLETION_MASS', 'DRAWS_PER_LINK', 'ArmModelError', 'LinkFactors',
           'apply_model_error', 'physical_body', 'rigid_body_violation']
