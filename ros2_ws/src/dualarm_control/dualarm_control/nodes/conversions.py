"""The one place where messages become ndarrays and back (SI units throughout).

Validation of incoming messages lives here too, so that every node rejects the same bad
input in the same words: :class:`MessageError` says what is wrong with a message.
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from dualarm_control.distribution.spatial import in_frame
from dualarm_control.estimation.uncertainty import standard_deviations
from dualarm_control.exchange import NANOSECONDS, stamp_nanoseconds
from dualarm_msgs.msg import LoadEstimate

Vector = NDArray[np.float64]
# No joint value, wrench component or tracking figure of this cell comes near this in SI
# units (rad, rad/s, N m, N, m); a larger one is a corrupt message, not a measurement.
MAX_MAGNITUDE = 1e6


def message_class(type_name: str):
    """Return the Python class of a message type 'pkg/msg/Name'.

    What rosidl_runtime_py.utilities.get_message does (that package is not among the wheels).
    """
    import importlib

    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class MessageError(ValueError):
    """An incoming message that must not reach a command; the text says why."""


def stamp_to_nanoseconds(stamp: Time) -> int:
    """Return a header stamp as integer nanoseconds (exact, for lockstep comparisons)."""
    return stamp_nanoseconds(stamp.sec, stamp.nanosec)


# --- building the loop's messages -----------------------------------------------------
def make_header(stamp: Time, frame_id: str) -> Header:
    """Return a Header of ``stamp`` in ``frame_id``."""
    return Header(stamp=stamp, frame_id=frame_id)


def nanoseconds_to_stamp(nanoseconds: int) -> Time:
    """Return integer nanoseconds as a header stamp."""
    return Time(sec=nanoseconds // NANOSECONDS, nanosec=nanoseconds % NANOSECONDS)


def joint_values(msg: JointState, field: str, expected_names: Sequence[str]) -> Vector:
    """Return ``msg.<field>`` ordered as ``expected_names``, checked.

    Joint names may come in any order; every expected joint must be present once, the field
    must have one value per name, and every value must be finite.
    """
    names = msg.name
    values = getattr(msg, field)
    if names == expected_names and len(values) == len(names):
        # the usual case, names in the expected order (a list like expected_names): the
        # same array as below without the look-ups
        return checked(np.array(values, dtype=float), field)
    names = list(names)
    if len(values) != len(names):
        raise MessageError(f'{field} has {len(values)} values for {len(names)} joint names')
    index = {name: i for i, name in enumerate(names)}
    if len(index) != len(names):
        raise MessageError(f'duplicate joint names: {names}')
    missing = [name for name in expected_names if name not in index]
    if missing:
        raise MessageError(f'missing joints {missing} (got {names})')
    unknown = sorted(set(names) - set(expected_names))
    if unknown:
        raise MessageError(f'unknown joints {unknown}')
    return checked(np.array([values[index[name]] for name in expected_names], dtype=float),
                   field)


def checked(array: Vector, what: str) -> Vector:
    """Return ``array`` if every value is finite and plausible (|v| <= MAX_MAGNITUDE)."""
    # one pass in Python: a NaN fails both comparisons, an infinity one (about ten times
    # faster than the numpy reductions below for the few values of a message)
    if all(-MAX_MAGNITUDE <= v <= MAX_MAGNITUDE for v in array.ravel().tolist()):
        return array
    if not np.all(np.isfinite(array)):
        raise MessageError(f'{what} is not finite: {array.tolist()}')
    if np.any(np.abs(array) > MAX_MAGNITUDE):
        raise MessageError(f'{what} is implausibly large (> {MAX_MAGNITUDE:g}): '
                           f'{array.tolist()}')
    return array


def tracking_values(msg, expected_names: Sequence[str]) -> tuple[Vector, Vector, Vector,
                                                                  NDArray[np.bool_]]:
    """Return a LeaderTracking's (position error, torque required, torque limit, at limit).

    The joints must be ``expected_names`` in that order (the leader publishes its own
    order), every array one value per joint, every number finite and plausible.
    """
    if list(msg.joint_names) != list(expected_names):
        raise MessageError(f'tracking joints {list(msg.joint_names)}, expected '
                           f'{list(expected_names)}')
    n = len(expected_names)
    for field in ('torque_required', 'torque_limit', 'joint_at_torque_limit'):
        if len(getattr(msg, field)) != n:
            raise MessageError(f'tracking {field} has {len(getattr(msg, field))} values for '
                               f'{n} joints')
    e = msg.position_error
    return (checked(np.array([e.x, e.y, e.z]), 'tracking position_error'),
            checked(np.array(msg.torque_required, dtype=float), 'tracking torque_required'),
            checked(np.array(msg.torque_limit, dtype=float), 'tracking torque_limit'),
            np.array(msg.joint_at_torque_limit, dtype=bool))


def make_joint_state(names: Sequence[str], stamp: Time, position: Vector | None = None,
                     velocity: Vector | None = None, effort: Vector | None = None,
                     frame_id: str = '') -> JointState:
    """Return a JointState with the given fields (empty where None)."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = list(names)
    if position is not None:
        msg.position = np.asarray(position, dtype=float).tolist()
    if velocity is not None:
        msg.velocity = np.asarray(velocity, dtype=float).tolist()
    if effort is not None:
        msg.effort = np.asarray(effort, dtype=float).tolist()
    return msg


def wrench_to_array(wrench: Wrench) -> Vector:
    """Return [fx, fy, fz, tx, ty, tz] [N, N m], checked finite and plausible."""
    return checked(np.array([wrench.force.x, wrench.force.y, wrench.force.z,
                             wrench.torque.x, wrench.torque.y, wrench.torque.z]), 'wrench')


def array_to_wrench(array: Vector, wrench: Wrench | None = None) -> Wrench:
    """Fill (or make) a Wrench from [fx, fy, fz, tx, ty, tz] [N, N m]."""
    wrench = wrench if wrench is not None else Wrench()
    force, torque = wrench.force, wrench.torque
    force.x, force.y, force.z, torque.x, torque.y, torque.z = np.asarray(
        array, dtype=float).tolist()
    return wrench


def make_wrench_stamped(array: Vector, stamp: Time, frame_id: str) -> WrenchStamped:
    """Return a WrenchStamped of [fx, fy, fz, tx, ty, tz] in ``frame_id``."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    array_to_wrench(array, msg.wrench)
    return msg


def wrench_in_frame(msg: WrenchStamped | None, worldMframe) -> Vector:
    """Return a checked wrench (6,) at the origin and in the axes of a frame; zero for None.

    ``msg`` is in that frame already, or in ``world`` about the world origin (any other
    frame_id is the caller's to refuse); ``worldMframe`` is the frame's pinocchio SE3.
    """
    if msg is None:
        return np.zeros(6)
    wrench = wrench_to_array(msg.wrench)
    return wrench if msg.header.frame_id != 'world' else in_frame(wrench, worldMframe)


def make_load_estimate(mass: float, com: Vector, inertia_com: NDArray[np.float64],
                       parameters: Vector, stamp: Time, frame_id: str, status: int, *,
                       status_message: str = '',
                       covariance: NDArray[np.float64] | None = None,
                       condition_number: float = 0.0, sample_count: int = 0,
                       residual_rms: Vector | None = None,
                       physically_consistent: bool = True) -> LoadEstimate:
    """Return a LoadEstimate (see its .msg for the frames and the parameter order)."""
    x, y, z = (float(v) for v in com)
    fields = {}
    if covariance is not None:
        fields['parameter_covariance'] = np.asarray(covariance, dtype=float).ravel()
    if residual_rms is not None:
        fields['residual_rms'] = np.asarray(residual_rms, dtype=float)
    return LoadEstimate(
        header=make_header(stamp, frame_id), status=int(status),
        status_message=str(status_message), mass=float(mass),
        center_of_mass=Vector3(x=x, y=y, z=z),
        inertia=np.asarray(inertia_com, dtype=float).ravel(),
        parameters=np.asarray(parameters, dtype=float), condition_number=float(condition_number),
        sample_count=int(sample_count), physically_consistent=bool(physically_consistent),
        **fields)


def estimate_to_message(estimate, frame_id: str) -> LoadEstimate:
    """Return a LoadEstimate from a :class:`dualarm_control.estimation.estimate.Estimate`."""
    msg = make_load_estimate(
        estimate.mass, estimate.com, estimate.inertia, estimate.parameters,
        nanoseconds_to_stamp(max(estimate.stamp_ns, 0)), frame_id, estimate.status,
        status_message=estimate.message, covariance=estimate.covariance,
        condition_number=estimate.condition_number, sample_count=estimate.samples,
        residual_rms=estimate.residual_rms, physically_consistent=estimate.consistent)
    msg.wrench_offset = np.asarray(estimate.bias, dtype=float).tolist()
    return msg


def message_to_estimate_fields(msg: LoadEstimate) -> dict:
    """Return a LoadEstimate's numbers as plain Python (for reports and JSON)."""
    covariance = np.asarray(msg.parameter_covariance, dtype=float).reshape(10, 10)
    return {
        'status': int(msg.status), 'status_message': msg.status_message,
        'frame_id': msg.header.frame_id, 'stamp_ns': stamp_to_nanoseconds(msg.header.stamp),
        'mass_kg': float(msg.mass),
        'com_m': [msg.center_of_mass.x, msg.center_of_mass.y, msg.center_of_mass.z],
        'inertia_kgm2': np.asarray(msg.inertia, dtype=float).reshape(3, 3).tolist(),
        'parameters': list(msg.parameters),
        'std': standard_deviations(covariance).tolist(),
        'condition_number': float(msg.condition_number), 'samples': int(msg.sample_count),
        'residual_rms': list(msg.residual_rms), 'wrench_offset': list(msg.wrench_offset),
        'physically_consistent': bool(msg.physically_consistent),
    }
