"""The one place where messages become ndarrays and back (SI units throughout).

Validation of incoming messages lives here too, so that every node rejects the same bad
input in the same words: :class:`MessageError` says what is wrong with a message.
"""

from __future__ import annotations

import array
from collections.abc import Sequence
import os

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from dualarm_control.distribution.spatial import in_frame
from dualarm_control.estimation.uncertainty import standard_deviations
from dualarm_msgs.msg import LoadEstimate

Vector = NDArray[np.float64]
NANOSECONDS = 1_000_000_000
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
    return stamp.sec * NANOSECONDS + stamp.nanosec


# --- building the loop's messages -----------------------------------------------------
# A generated message's __init__ reads its keyword arguments, imports its field types and
# sets each field through its property: 7 us a JointState, 10 us a WrenchStamped, some
# 70 us of every 1 ms step of a composed cell. The builders below fill the fields' slots
# (rosidl names them '_' + field, plus '_check_fields') with values of the exact types the
# properties store (int, float, str, list of str, array('d'), the nested messages): 2.1 and
# 1.4 us. With ROS_PYTHON_CHECK_FIELDS=1 (the properties then check every value), or if a
# message built so differs from its constructor's (checked once, at import), they use the
# constructors.
_new = object.__new__


def _bare(cls):
    """Return a message of ``cls`` without its fields (each must be set)."""
    msg = _new(cls)
    msg._check_fields = False
    return msg


def _fast_stamp(nanoseconds: int) -> Time:
    stamp = _bare(Time)
    stamp._sec, stamp._nanosec = divmod(nanoseconds, NANOSECONDS)
    return stamp


def _fast_header(stamp: Time, frame_id: str) -> Header:
    header = _bare(Header)
    header._stamp, header._frame_id = stamp, frame_id
    return header


def _fast_joint_state(names, stamp, position, velocity, effort, frame_id) -> JointState:
    msg = _bare(JointState)
    msg._header = _fast_header(stamp, frame_id)
    msg._name = list(names)
    msg._position = _doubles(position)
    msg._velocity = _doubles(velocity)
    msg._effort = _doubles(effort)
    return msg


def _doubles(values) -> array.array:
    if values is None:
        return array.array('d')
    return array.array('d', np.asarray(values, dtype=float).tobytes())   # native float64


def _fast_wrench(values: Vector) -> Wrench:
    wrench, force, torque = _bare(Wrench), _bare(Vector3), _bare(Vector3)
    (force._x, force._y, force._z, torque._x, torque._y,
     torque._z) = np.asarray(values, dtype=float).tolist()
    wrench._force, wrench._torque = force, torque
    return wrench


def _fast_wrench_stamped(values: Vector, stamp: Time, frame_id: str) -> WrenchStamped:
    msg = _bare(WrenchStamped)
    msg._header = _fast_header(stamp, frame_id)
    msg._wrench = _fast_wrench(values)
    return msg


class _Plan:
    """How :func:`build_message` fills a class's slots, read from one default instance.

    Per field, what its property stores with the checks off: an array.array of the field's
    typecode (sequences of numbers), a numpy array of its dtype (fixed-size arrays), or the
    value itself (numbers, strings, lists, nested messages); and the default of a field not
    given (a fresh empty container, a new default nested message, the number or string).
    """

    def __init__(self, cls) -> None:
        prototype = cls()
        self.names = frozenset(cls.get_fields_and_field_types())
        self.fields = []        # (name, slot, kind, detail)
        for name in cls.get_fields_and_field_types():
            value = getattr(prototype, name)
            if isinstance(value, array.array):
                kind, detail = 'array', value.typecode
            elif isinstance(value, np.ndarray):
                kind, detail = 'numpy', value
            elif isinstance(value, (bool, int, float, str)):
                kind, detail = 'value', value
            elif isinstance(value, list):
                kind, detail = 'list', None
            else:
                kind, detail = 'message', type(value)
            self.fields.append((name, '_' + name, kind, detail))


_PLANS: dict[type, _Plan] = {}


def build_message(cls, **fields):
    """Return ``cls(**fields)``, built by filling its slots (see above; 1.5-3x faster).

    The loop's four commonest messages have builders of their own above, 1-3 us faster each
    than this generic one (make_joint_state, make_wrench_stamped, make_header, stamps).

    A field takes what its property would store: a sequence of numbers as an array.array
    (from any sequence or ndarray), a fixed-size array as a numpy array of its dtype,
    anything else as given (a list is not copied). An unknown field raises TypeError.
    """
    return _build(cls, fields) if _FAST else cls(**fields)


def _build(cls, fields: dict):
    plan = _PLANS.get(cls)
    if plan is None:
        plan = _PLANS[cls] = _Plan(cls)
    if not plan.names.issuperset(fields):
        raise TypeError(f'{cls.__name__} has no fields {sorted(set(fields) - plan.names)}')
    msg = _bare(cls)
    for name, slot, kind, detail in plan.fields:
        if name in fields:
            value = fields[name]
            if kind == 'array':
                value = array.array(detail, value.tolist() if isinstance(value, np.ndarray)
                                    else value)
            elif kind == 'numpy':
                value = np.array(value, dtype=detail.dtype)
        elif kind == 'value':
            value = detail
        elif kind == 'list':
            value = []
        elif kind == 'array':
            value = array.array(detail)
        elif kind == 'numpy':
            value = detail.copy()
        else:
            value = _build(detail, {})
        setattr(msg, slot, value)
    return msg


def make_header(stamp: Time, frame_id: str) -> Header:
    """Return a Header of ``stamp`` in ``frame_id``."""
    if _FAST:
        return _fast_header(stamp, frame_id)
    return Header(stamp=stamp, frame_id=frame_id)


def nanoseconds_to_stamp(nanoseconds: int) -> Time:
    """Return integer nanoseconds as a header stamp."""
    if _FAST:
        return _fast_stamp(int(nanoseconds))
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
    if _FAST:
        return _fast_joint_state(names, stamp, position, velocity, effort, frame_id)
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
    if wrench is None and _FAST:
        return _fast_wrench(array)
    wrench = wrench if wrench is not None else Wrench()
    force, torque = wrench.force, wrench.torque
    force.x, force.y, force.z, torque.x, torque.y, torque.z = np.asarray(
        array, dtype=float).tolist()
    return wrench


def make_wrench_stamped(array: Vector, stamp: Time, frame_id: str) -> WrenchStamped:
    """Return a WrenchStamped of [fx, fy, fz, tx, ty, tz] in ``frame_id``."""
    if _FAST:
        return _fast_wrench_stamped(array, stamp, frame_id)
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
                       parameters: Vector, stamp: Time, frame_id: str, status: int,
                       status_message: str = '',
                       covariance: NDArray[np.float64] | None = None,
                       condition_number: float = 0.0, sample_count: int = 0,
                       residual_rms: Vector | None = None,
                       physically_consistent: bool = True) -> LoadEstimate:
    """Return a LoadEstimate (see its .msg for the frames and the parameter order).

    By :func:`build_message` (an estimate's message with its covariance: 15 -> 7.7 us).
    """
    x, y, z = (float(v) for v in com)
    fields = {}
    if covariance is not None:
        fields['parameter_covariance'] = np.asarray(covariance, dtype=float).ravel()
    if residual_rms is not None:
        fields['residual_rms'] = np.asarray(residual_rms, dtype=float)
    return build_message(
        LoadEstimate, header=make_header(stamp, frame_id), status=int(status),
        status_message=str(status_message), mass=float(mass),
        center_of_mass=build_message(Vector3, x=x, y=y, z=z),
        inertia=np.asarray(inertia_com, dtype=float).ravel(),
        parameters=np.asarray(parameters, dtype=float), condition_number=float(condition_number),
        sample_count=int(sample_count), physically_consistent=bool(physically_consistent),
        **fields)


def estimate_to_message(estimate, frame_id: str) -> LoadEstimate:
    """Return a LoadEstimate from a :class:`dualarm_control.estimation.estimate.Estimate`."""
    msg = make_load_estimate(
        estimate.mass, estimate.com, estimate.inertia, estimate.parameters,
        nanoseconds_to_stamp(max(estimate.stamp_ns, 0)), frame_id, estimate.status,
        estimate.message, estimate.covariance, estimate.condition_number, estimate.samples,
        estimate.residual_rms, estimate.consistent)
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


def _fast_builders_agree() -> bool:
    """Whether the slot-filling builders give what the constructors give (see above)."""
    from dualarm_msgs.msg import CompensationStatus, LeaderTracking

    if Time()._check_fields:
        return False                        # ROS_PYTHON_CHECK_FIELDS=1: check every value
    stamp = Time(sec=12, nanosec=345)
    header = Header(stamp=stamp, frame_id='f')
    values = [0.5, -1.25, 3.0, 1e-3, -7.0, 2.0]
    wrench = Wrench(force=Vector3(x=0.5, y=-1.25, z=3.0), torque=Vector3(x=1e-3, y=-7.0, z=2.0))
    built = {
        CompensationStatus: {'header': header, 'joint_names': ['a'],
                             'joint_at_torque_limit': [True], 'torque_correction': [0.5],
                             'b1': 0.25, 'strategy': 's', 'compensation_active': True},
        LeaderTracking: {'position_error': Vector3(x=1.0), 'torque_limit': [2.0],
                         'error_exceeds_bound': True},
        LoadEstimate: {'inertia': np.arange(9.0), 'parameters': [1.0, 2.0]},
    }
    try:
        return (_fast_stamp(12 * NANOSECONDS + 345) == stamp
                and _fast_joint_state(['a', 'b'], stamp, [1.0, 2.0], [3.0, 4.0], None, 'f')
                == JointState(header=header, name=['a', 'b'], position=[1.0, 2.0],
                              velocity=[3.0, 4.0])
                and _fast_wrench_stamped(np.array(values), stamp, 'f')
                == WrenchStamped(header=header, wrench=wrench)
                and all(_build(cls, fields) == cls(**fields) and _build(cls, {}) == cls()
                        for cls, fields in built.items()))
    except (AttributeError, TypeError):     # another rosidl's slots
        return False


# DUALARM_FAST_MESSAGES=off: the constructors always (to measure what the builders buy:
# scripts/bench_infrastructure.py)
FAST_MESSAGES_VARIABLE = 'DUALARM_FAST_MESSAGES'
_FAST = os.environ.get(FAST_MESSAGES_VARIABLE, '') != 'off' and _fast_builders_agree()
