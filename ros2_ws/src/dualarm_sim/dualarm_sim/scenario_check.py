"""Check a scenario (a ROS 2 parameters file) against the nodes' parameter specs, before a run.

rclpy ignores a parameter that a node does not declare, without a word, and a node that
declared a float parameter dies at start when the file gives an integer. So the starter,
and every script that takes a parameters file, checks each section and key here first:
unknown names are refused with the closest known one, types with the fix, values with
what the parameter accepts (:meth:`ParameterSpec.check`). No ROS.

Types follow rclpy's: a parameter's type is its default's (an empty list default is an
array of floats), a float parameter takes no integer (``3`` -> ``3.0``), an integer one no
float, a list of floats no integer element. The YAML is read as ROS 2 reads it, ``1e-3``
a float (PyYAML alone reads it as a string).
"""

from __future__ import annotations

from collections.abc import Mapping
import difflib
from pathlib import Path
from typing import Any

import yaml

from dualarm_control.config import ConfigError, ParameterSpec, RosYamlLoader, section_node

# rclpy's own parameter, which every node declares
ROS_PARAMETERS = ('use_sim_time',)
# what the starter sets itself, and the option that sets it
STARTER_PARAMETERS = {'duration': '--duration', 'control_period': '--rate',
                      'clock_mode': '--realtime', 'autostart': None, 'strategy': '--strategy'}


# the cell's nodes as (package, executable), in the order the starter starts them
CELL_NODES = (
    ('dualarm_control', 'leader_position_controller'),
    ('dualarm_control', 'follower_force_controller'),
    ('dualarm_control', 'compensation_supervisor'),
    ('dualarm_control', 'load_estimator'),
    ('dualarm_sim', 'plant_simulator'),
)
# nodes of a real cell that the starter does not run (it runs the simulator instead): their
# sections are checked in a parameters file, not set by -p, not in a run's parameters
REAL_CELL_NODES = ('ros2_control_adapter',)
CELL_SECTION = '/**'    # a parameters file's section for every node (rcl's wildcard)


class ScenarioError(ConfigError):
    """A parameters file the cell cannot run: one line per problem."""


def node_parameters() -> dict[str, tuple[ParameterSpec, ...]]:
    """Return every node of the cell by name with the specs it declares (one map)."""
    from dualarm_control.cell_parameters import control_node_parameters
    from dualarm_control.exchange import INPUT_PARAMETERS
    from dualarm_sim.simulator_parameters import SIMULATOR_PARAMETERS

    return {'plant_simulator': SIMULATOR_PARAMETERS + INPUT_PARAMETERS,
            **control_node_parameters()}


def read_yaml(path: str | Path) -> Any:
    """Return a YAML file's content as ROS 2 reads it; ScenarioError in one line if not."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise ScenarioError(f'{path}: no such file') from None
    except OSError as error:
        raise ScenarioError(f'{path}: {error.strerror}') from None
    try:
        return yaml.load(text, Loader=RosYamlLoader)       # noqa: S506 - a SafeLoader
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        problem = getattr(error, 'problem', None) or str(error).splitlines()[0]
        raise ScenarioError(f'{path}: not valid YAML{where}: {problem}') from None


def closest(name: str, known) -> str:
    """Return '; did you mean X?' for the closest known name, or ''."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f'; did you mean {match[0]}?' if match else ''


def _yaml_text(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return '[' + ', '.join(_yaml_text(v) for v in value) + ']'
    return repr(value) if isinstance(value, str) else str(value)


def _as_float_text(value: Any) -> str:
    if isinstance(value, list):
        return '[' + ', '.join(_as_float_text(v) for v in value) + ']'
    if isinstance(value, int) and not isinstance(value, bool):
        return f'{value}.0'
    return _yaml_text(value)


def type_problem(spec: ParameterSpec, value: Any) -> str | None:
    """Return what is wrong with ``value``'s type for ``spec`` as rclpy types it, or None."""
    default = spec.default
    if isinstance(default, bool):
        return None if isinstance(value, bool) else 'expected true or false'
    if isinstance(default, int):
        if isinstance(value, int) and not isinstance(value, bool):
            return None
        if isinstance(value, float) and value.is_integer():
            return f'an integer parameter: write {int(value)}'
        return 'expected an integer'
    if isinstance(default, float):
        if isinstance(value, float):
            return None
        if isinstance(value, int) and not isinstance(value, bool):
            return f'a float parameter: write {value}.0'
        return 'expected a number'
    if isinstance(default, str):
        return None if isinstance(value, str) else f'expected a string, e.g. {str(value)!r}'
    if isinstance(default, (list, tuple)):
        if not isinstance(value, list):
            return 'expected a list, e.g. [' + _yaml_text(value) + ']'
        element = default[0] if default else 0.0
        element = next((kind() for kind in (bool, int, float, str) if isinstance(element, kind)),
                       element)                      # numpy's float64 is a float
        if isinstance(element, float) and any(isinstance(v, int) and not isinstance(v, bool)
                                              for v in value):
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                return f'a list of floats: write {_as_float_text(value)}'
        kinds = {type(v) for v in value}
        wanted = type(element)
        if value and kinds != {wanted} and not (wanted is float and kinds <= {int, float}):
            return f'expected a list of {wanted.__name__}s'
    return None


def check_values(node: str, values: Mapping[str, Any],
                 specs: tuple[ParameterSpec, ...], where: str = '',
                 context: Mapping[str, Any] | None = None) -> list[str]:
    """Return one line per problem of ``node``'s ``values`` against its ``specs``.

    With ``context`` (the node's other values as it will run: its file's, the starter's)
    the values are also checked against each other (:meth:`ParameterSpec.related_problem`),
    once each passes alone: a bound no single value breaks, as ``resolve`` checks it.
    """
    by_name = {spec.name: spec for spec in specs}
    problems = []
    for name, value in values.items():
        spec = by_name.get(name)
        if spec is None:
            if name not in ROS_PARAMETERS:
                problems.append(f'{where}{node}: unknown parameter {name!r}'
                                f'{closest(name, by_name)}')
            continue
        shown = _yaml_text(value)
        problem = type_problem(spec, value)
        if problem is None:
            try:
                spec.check(value)
            except ConfigError as error:
                problem = _without_name(str(error), name, value)
        if problem is not None:
            problems.append(f'{where}{node}: {name}: {shown}: {problem}')
    if context is None or problems:
        return problems
    every = {spec.name: spec.default for spec in specs}
    every.update({name: value for name, value in {**context, **values}.items()
                  if name in by_name})
    for spec in specs:
        problem = spec.related_problem(every)
        if problem is not None:
            problems.append(f'{where}{node}: {spec.name}: {_yaml_text(every[spec.name])}: '
                            f'{problem}')
    return problems


def _without_name(message: str, name: str, value: Any) -> str:
    """Return a ConfigError's text without its leading "parameter 'name' = value"."""
    for prefix in (f'parameter {name!r} = {value!r}', f'parameter {name!r}'):
        if message.startswith(prefix):
            return message[len(prefix):].lstrip(':').strip()
    return message


def _flatten(values: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Return ROS 2's dotted names for nested parameter mappings."""
    flat = {}
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def scenario_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """Return each node's ros__parameters of a parameters file, checked; ScenarioError if not.

    The one reader of a scenario, for the starter, the twin and the scripts (the nodes read
    the same file the same way through rcl). Every section must name a node of the cell
    (``name``, ``/name``, ``/**/name`` or ``/ns/name``: config.section_node), or be the
    cell's own ``/**`` section (CELL_SECTION: rcl gives its keys to every node), and hold
    only ``ros__parameters``. Every key of a node's section must be one its node declares,
    of its type and range; every key of the cell's section one that some node declares, and
    it goes to each node that does (checked against each). Two sections of one node merge,
    the later over the earlier, as rcl applies them; a key said in the cell's section and
    again in a node's is refused: each fact is said once. The cell's section comes last
    in the file (rcl merges a command line's ``-p`` into it: before a node's own section,
    that section would win over ``-p``).
    """
    content = read_yaml(path)
    if content is None:
        return {}
    if not isinstance(content, Mapping):
        raise ScenarioError(f'{path}: expected node sections (node: ros__parameters: ...), '
                            f'got a {type(content).__name__}')
    nodes = node_parameters()
    sections: dict[str, dict[str, Any]] = {}
    cell: dict[str, Any] = {}
    own: dict[str, set[str]] = {}
    problems = []
    keys = [str(section) for section in content]
    if CELL_SECTION in keys and keys[-1] != CELL_SECTION:
        problems.append(f'{path}: the {CELL_SECTION} section must come last: rcl keeps it '
                        "and a command line's -p NAME:=VALUE in one entry, so with a node's "
                        'section after it that section would win over -p')
    for section, body in content.items():
        node = CELL_SECTION if str(section) == CELL_SECTION else section_node(section)
        if node not in nodes and node != CELL_SECTION:
            named = str(node or section).lstrip('/')
            problems.append(f'{path}: unknown node section {section!r}'
                            f'{closest(named, nodes)} (nodes: {", ".join(nodes)}; '
                            f'{CELL_SECTION}: the whole cell)')
            continue
        if not isinstance(body, Mapping) or set(body) - {'ros__parameters'}:
            problems.append(f'{path}: {node}: expected only ros__parameters under it')
            continue
        values = body.get('ros__parameters') or {}
        if not isinstance(values, Mapping):
            problems.append(f'{path}: {node}: ros__parameters must map names to values')
            continue
        values = _flatten(values)
        if node == CELL_SECTION:
            problems += _cell_problems(values, nodes, f'{path}: ')
            cell.update(values)
            for name, value in values.items():
                for other, specs in nodes.items():
                    if any(spec.name == name for spec in specs):
                        sections.setdefault(other, {})[name] = value
            continue
        problems += check_values(node, values, nodes[node], f'{path}: ')
        own.setdefault(node, set()).update(values)
        sections[node] = {**sections.get(node, {}), **values}
    for node, names in own.items():
        twice = sorted(names & set(cell))
        if twice:
            problems.append(f'{path}: {node}: {", ".join(twice)} said in {CELL_SECTION} '
                            f'too: say each once (in {CELL_SECTION} if every node that '
                            'declares it takes the same value)')
    if problems:
        raise ScenarioError('\n'.join(problems))
    return sections


def _cell_problems(values: Mapping[str, Any], nodes: Mapping[str, tuple[ParameterSpec, ...]],
                   where: str) -> list[str]:
    """Return one line per key of the cell's section that no node takes, or one refuses."""
    problems = []
    every = {spec.name for specs in nodes.values() for spec in specs}
    for name, value in values.items():
        takers = [node for node, specs in nodes.items()
                  if any(spec.name == name for spec in specs)]
        if not takers and name not in ROS_PARAMETERS:
            problems.append(f'{where}{CELL_SECTION}: no node declares {name!r}'
                            f'{closest(name, every)}')
        for node in takers:
            problems += check_values(node, {name: value}, nodes[node], where)
    return problems


def node_section(path: str | Path, node: str) -> dict[str, Any]:
    """Return ``node``'s parameters of a scenario file, its cell section's included, checked."""
    return scenario_sections(path).get(node, {})


def parse_assignment(text: str) -> tuple[str, str, Any]:
    """Return (node, name, value) of ``node.name:=value`` (the value read as YAML, as ros2)."""
    target, sep, raw = text.partition(':=')
    node, dot, name = target.partition('.')
    if not sep or not dot or not node or not name:
        raise ScenarioError(f'-p {text}: expected NODE.NAME:=VALUE, e.g. '
                            'plant_simulator.load_mass:=3.0')
    value = assignment_value(raw)
    nodes = node_parameters()
    if node not in nodes:
        raise ScenarioError(f'-p {text}: unknown node {node!r}{closest(node, nodes)}')
    if node in REAL_CELL_NODES:
        raise ScenarioError(f'-p {text}: the starter does not run {node} (a real cell '
                            'does, in place of the simulator)')
    if name in STARTER_PARAMETERS:
        option = STARTER_PARAMETERS[name]
        raise ScenarioError(f'-p {text}: the starter sets {name}'
                            + (f'; use {option}' if option else ''))
    problems = check_values(node, {name: value}, nodes[node], '-p ')
    if problems:
        raise ScenarioError('\n'.join(problems))
    return node, name, value


def resolved_parameters(files: Mapping[str, list[Path]], given: Mapping[str, Mapping[str, Any]],
                        starter: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Return what each node runs with: its specs' defaults, its files in order, then -p.

    :param files: by node, the parameters files it is given (each checked), in order.
    :param given: by node, the run's -p values; ``starter`` the starter's own, last.
    """
    nodes = node_parameters()
    read = {path: scenario_sections(path) for paths in files.values() for path in set(paths)}
    result = {}
    for node, specs in nodes.items():
        if node in REAL_CELL_NODES:
            continue
        values = {spec.name: spec.default for spec in specs}
        for path in files.get(node, ()):
            values.update(read[path].get(node, {}))
        values.update(given.get(node, {}))
        values.update(starter.get(node, {}))
        result[node] = {name: (list(value) if isinstance(value, tuple) else value)
                        for name, value in values.items() if name not in ROS_PARAMETERS}
    return result


def assignment_value(raw: str) -> Any:
    """Return the value of a ``name:=value``'s right side as ros2 reads it (YAML; else text)."""
    if not raw.strip():
        return ''
    try:
        return yaml.load(raw, Loader=RosYamlLoader)         # noqa: S506 - a SafeLoader
    except yaml.YAMLError:
        return raw


def assignment_values(assignments: list[str]) -> dict[str, Any]:
    """Return the values of ``name:=value`` strings (as ros2 reads them: YAML)."""
    return {name: assignment_value(raw)
            for name, _, raw in (text.partition(':=') for text in assignments)}
