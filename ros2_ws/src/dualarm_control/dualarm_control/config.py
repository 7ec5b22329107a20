"""Parameters as data: each node's parameters are a tuple of ParameterSpec, checked here.

The nodes declare them through :mod:`dualarm_control.nodes.parameters`; the core, the
scripts and the tests read the same specs and scenario files without ROS.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
import math
import re
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from dualarm_control.arm_description import load_arm
from dualarm_control.arm_model import ArmModel


class ConfigError(ValueError):
    """A parameter value the cell cannot run with; the text names the parameter."""


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its default, a description with the unit, and what it accepts.

    :ivar low, high: inclusive range of a number, or of every number of a list.
    :ivar choices: the accepted strings.
    :ivar lengths: the accepted lengths of a list.
    :ivar read_only: fixed after start (structure, not tuning).
    :ivar relation: a bound that involves the node's other parameters: the names it reads
        and a function of this value and theirs (in that order) that returns what is wrong,
        or None (:meth:`related_problem`; ``force_ki * control_period < 1``, say).
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    lengths: tuple[int, ...] | None = None
    read_only: bool = True
    relation: tuple[tuple[str, ...], Callable[..., str | None]] | None = None

    def check(self, value: Any) -> Any:
        """Return ``value`` if this parameter accepts it, else raise ConfigError.

        A list parameter (its default is a list) takes a list or tuple only; a ranged one
        takes a number or a list of numbers (not bool, not NaN), each within [low, high].
        """
        if self.choices is not None and value not in self.choices:
            raise ConfigError(f'parameter {self.name!r} = {value!r}: expected one of '
                              f'{list(self.choices)}')
        is_list = isinstance(self.default, (list, tuple))
        if is_list and not isinstance(value, (list, tuple)):
            raise ConfigError(f'parameter {self.name!r} = {value!r}: expected a list')
        if self.lengths is not None and len(value) not in self.lengths:
            raise ConfigError(f'parameter {self.name!r} needs '
                              f'{" or ".join(map(str, self.lengths))} values, got '
                              f'{len(value)}: {list(value)!r}')
        if self.low is not None or self.high is not None:
            for number in value if isinstance(value, (list, tuple)) else [value]:
                if isinstance(number, bool) or not isinstance(number, (int, float)):
                    raise ConfigError(f'parameter {self.name!r} = {value!r}: expected '
                                      f'{"numbers" if is_list else "a number"}')
                if (math.isnan(number) or (self.low is not None and number < self.low)
                        or (self.high is not None and number > self.high)):
                    raise ConfigError(f'parameter {self.name!r} = {value!r} is outside the '
                                      f'accepted range [{self.low}, {self.high}]')
        return value

    def related_problem(self, values: Mapping[str, Any]) -> str | None:
        """Return what is wrong with this parameter against the others of ``values``, or None.

        ``values``: the node's checked values by name, this one's among them.
        """
        if self.relation is None:
            return None
        names, problem = self.relation
        return problem(values[self.name], *(values[name] for name in names))


_SPEC = 'parameter_spec'      # the metadata key of a settings field that is a parameter


def setting(default: Any, description: str, low: float | None = None,
            high: float | None = None, **spec: Any) -> Any:
    """Declare a settings dataclass field that is also a node parameter of the same name.

    The field's default is the parameter's (a tuple field's parameter takes a list);
    ``description`` (with the unit), ``low``, ``high`` and the other ParameterSpec fields
    (choices, lengths, read_only, relation) make its spec. :func:`setting_specs` returns
    the specs of a settings class, :func:`settings_from` builds it from checked values:
    each parameter is said once, in its settings class.
    """
    return field(default=default,
                 metadata={_SPEC: dict(description=description, low=low, high=high, **spec)})


def setting_specs(settings_class, prefix: str = '') -> tuple[ParameterSpec, ...]:
    """Return the ParameterSpec of every :func:`setting` field of ``settings_class``.

    ``prefix``: put before each field's name in its parameter's (``safety_``, say).
    """
    return tuple(ParameterSpec(prefix + f.name, list(f.default) if isinstance(f.default, tuple)
                               else f.default, **f.metadata[_SPEC])
                 for f in fields(settings_class) if _SPEC in f.metadata)


def settings_from(settings_class, values: Mapping[str, Any], prefix: str = '',
                  **others: Any):
    """Return ``settings_class`` from a node's checked values (names of :func:`setting_specs`).

    Each value takes its field's type (YAML gives ints where floats are meant, lists where
    the settings keep tuples); ``others``: the fields that are not parameters, or a
    parameter's value as the settings take it (derived from others).
    """
    taken = {f.name: _as_type(f.default, values[prefix + f.name])
             for f in fields(settings_class) if _SPEC in f.metadata}
    return settings_class(**{**taken, **others})


def _as_type(default: Any, value: Any) -> Any:
    if isinstance(default, bool):
        return bool(value)
    if isinstance(default, int):
        return int(value)
    if isinstance(default, float):
        return float(value)
    if isinstance(default, tuple):
        return tuple(float(v) for v in value)
    return value


def resolve(specs: Iterable[ParameterSpec], values: Mapping[str, Any]) -> dict[str, Any]:
    """Return every spec's value (given or default), checked; refuse unknown names.

    Each value is checked alone (:meth:`ParameterSpec.check`), then against the others
    (:meth:`ParameterSpec.related_problem`).
    """
    specs = tuple(specs)
    known = {spec.name for spec in specs}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f'unknown parameters {unknown}')
    resolved = {spec.name: spec.check(values.get(spec.name, spec.default)) for spec in specs}
    check_relations(specs, resolved)
    return resolved


def check_relations(specs: Iterable[ParameterSpec], values: Mapping[str, Any]) -> None:
    """Raise ConfigError naming the first parameter of ``values`` its relation refuses.

    ``values``: every spec's value, each checked alone already.
    """
    for spec in specs:
        problem = spec.related_problem(values)
        if problem is not None:
            raise ConfigError(f'parameter {spec.name!r} = {values[spec.name]!r}: {problem}')


class RosYamlLoader(yaml.SafeLoader):
    """YAML as ROS 2's parameter parser reads it: ``1e-3`` and ``-2E5`` are floats."""


RosYamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def section_node(key: Any) -> str | None:
    """Return the node name a section of a ROS 2 parameters file is for (None: not one).

    As rcl reads the file: ``name`` or ``/name`` is the node ``name`` in the root namespace,
    ``/**/name`` the node ``name`` in any namespace (how the cell's scenario files say it,
    so that a node started by hand with ``-r __ns:=/cell9`` takes its section too),
    ``/cell9/name`` the node ``name`` in /cell9. Wildcards in other places (``/**``, ``*``)
    are not sections of one node here: None.
    """
    parts = str(key).lstrip('/').split('/')
    *namespace, node = parts
    if not _NAME.fullmatch(node) or any(
            not (_NAME.fullmatch(part) or part == '**' and index == 0)
            for index, part in enumerate(namespace)):
        return None
    return node


def floats(values: Sequence[Any]) -> tuple[float, ...]:
    """Return a parameter list as floats (YAML may give ints)."""
    return tuple(float(v) for v in values)


# The cell's default layout: each arm's base origin in world [m]. The follower stands on a
# 0.3 m pedestal, 0.8 m along x from the leader, same heading: along the paper's trajectory
# (Eqs. 47-50) its inverse kinematics stays on one branch inside the joint limits, with the
# smallest singular value of its Jacobian at 0.18 or more.
DEFAULT_BASE_XYZ = {'leader': (0.0, 0.0, 0.0), 'follower': (0.8, 0.0, 0.3)}

GRAVITY_PARAMETER = ParameterSpec('gravity', [0.0, 0.0, -9.81],
                                  'gravity in world [m/s^2]; zeros: off', lengths=(3,))


def arm_parameters(base_xyz: Sequence[float] = (0.0, 0.0, 0.0),
                   base_rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[ParameterSpec, ...]:
    """Return the specs that describe one arm's model (no load in it), unprefixed."""
    return (
        ParameterSpec('arm', 'puma560', "arm model: 'puma560', 'ur5', 'panda' or a URDF"),
        ParameterSpec('base_xyz', list(base_xyz), 'arm base origin in world [m]', lengths=(3,)),
        ParameterSpec('base_rpy', list(base_rpy), 'arm base orientation in world [rad]',
                      lengths=(3,)),
        ParameterSpec('torque_limits', [], "joint torque limits [N m]; empty: the arm's",
                      1e-9, 1e6),
    )


def role_arm_parameters(role: str, exclude: Iterable[str] = ()) -> tuple[ParameterSpec, ...]:
    """Return :func:`arm_parameters` named ``<role>_...``, as every node that models it has.

    One name per fact of the cell: the leader's arm is ``leader_arm`` in the plant, the
    leader's controller, the supervisor and the estimator alike, so a scenario's ``/**``
    section says it once.
    """
    exclude = set(exclude)
    return tuple(ParameterSpec(f'{role}_{s.name}', s.default, f'{role} {s.description}',
                               s.low, s.high, s.choices, s.lengths)
                 for s in arm_parameters(DEFAULT_BASE_XYZ[role]) if s.name not in exclude)


def role_arm(values: Mapping[str, Any], role: str) -> ArmModel:
    """Load ``role``'s arm from a node's ``<role>_*`` values (:func:`role_arm_parameters`).

    What every node that models that arm calls (its own arm for a controller): the model in
    the node's ``gravity``, with ``<role>_torque_limits`` where the node declares them (the
    arm's own where it does not, or they are empty), its frames named ``<role>_...``.
    """
    return arm_from_parameters(
        role_arm_values(values, role, {'gravity': values['gravity'], 'torque_limits': []}),
        f'{role}_')


def role_arm_values(values: Mapping[str, Any], role: str,
                    defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Return one role's arm values (prefix removed), completed by ``defaults``."""
    prefix = f'{role}_'
    arm = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
    for name, value in defaults.items():
        arm.setdefault(name, value)
    return arm


def arm_from_parameters(values: Mapping[str, Any], prefix: str) -> ArmModel:
    """Load the arm that :func:`arm_parameters` describe, with ``prefix`` on its names.

    ``prefix`` names its frames and, in an error, the parameters (``leader_arm``, say).
    """
    base = pin.SE3(pin.rpy.rpyToMatrix(*floats(values['base_rpy'])),
                   np.asarray(floats(values['base_xyz'])))
    try:
        arm = load_arm(values['arm'], prefix, base_placement=base,
                       gravity=floats(values['gravity']))
    except (ValueError, KeyError, FileNotFoundError) as error:
        raise ConfigError(f'parameter {prefix}arm = {values["arm"]!r}: {error}') from error
    limits = floats(values['torque_limits'])
    if limits:
        if len(limits) != arm.nv:
            raise ConfigError(f"parameter '{prefix}torque_limits' needs {arm.nv} values, got "
                              f'{len(limits)}')
        arm.model.effortLimit = np.asarray(limits)
    return arm
