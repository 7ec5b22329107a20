"""What a run is asked for (RunOptions), checked and resolved before anything starts."""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
from typing import Any

from dualarm_control.exchange import DEFAULT_CONTROL_PERIOD
from dualarm_control.supervisor import STRATEGIES
from dualarm_sim.bringup.starter.install_paths import scenario_path

# five processes in real time exchange at 250 Hz (physics still at the scenario's dt): on a
# 2-core machine they keep that rate with <= 1 % late commands, not 500 Hz or 1 kHz
# (docs/realtime.md); composed keeps 1 kHz
REALTIME_PROCESSES_PERIOD = 0.004    # [s]


@dataclass
class RunOptions:
    """What scripts/run_cell.py was asked for."""

    scenario: str = 'paper_section4'
    strategy: str | None = None      # None: the scenario's (its supervisor's), else the default
    duration: float | None = None
    report: Path = Path('out/run')
    domain_id: int | None = None
    progress: bool = True
    timeout: float = 600.0
    bag: Path | None = None          # None: no recording
    overwrite: bool = False          # an existing bag folder is replaced (else refused)
    composed: bool = False           # every node in this process, on one executor
    realtime: bool = False           # the plant on its wall-clock timer (clock_mode realtime)
    control_period: float | None = None   # [s] the exchange; None: the scenario's
    priorities: bool = True          # realtime: each process's class (transport/scheduling.py)
    keep_rate: bool = False          # realtime: run at the rate even if predicted not kept
    namespace: str = '/'             # the cell's: its nodes, topics and service under it
    live: int | None = None          # the Foxglove live view's port (bringup/live_view.py)
    allow_others: bool = False       # nodes it did not start may publish the loop's topics
    extra: dict[str, list[str]] = field(default_factory=dict)
    # run_cell.py -p NODE.NAME:=VALUE, checked (scenario_check.parse_assignment): by node
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)


def resolve_run(options: RunOptions) -> tuple[RunOptions, Path, float, float]:
    """Check a run's options and scenario; return the options, scenario, duration, period.

    Every section and key of the scenario and of the -p parameters is checked, then each
    node's values against each other as it will run (the run's control period among them),
    the leader's trajectory against the duration, the domain id, and the report and bag
    folders (check_outputs), before anything starts. The options come back with the strategy
    set (the scenario's own, else the default); duration and control period in seconds.
    """
    from dualarm_sim.bringup.starter.dds_environment import check_domain_id
    from dualarm_sim.scenario_check import (
        REAL_CELL_NODES,
        ScenarioError,
        check_values,
        node_parameters,
        scenario_sections,
    )

    check_namespace(options.namespace)
    if options.domain_id is not None:
        check_domain_id(options.domain_id)
    if options.strategy is not None and options.strategy not in STRATEGIES:
        raise ValueError(f'strategy must be one of {STRATEGIES}, got {options.strategy!r}')
    scenario = scenario_path(options.scenario)
    sections = scenario_sections(scenario)       # every section and key, before a start
    specs = node_parameters()
    problems = [line for node, values in options.parameters.items()
                for line in check_values(node, values, specs[node], '-p ')]
    if problems:
        raise ScenarioError('\n'.join(problems))
    if options.strategy is None:                 # the scenario's own, else the default
        supervisor = {spec.name: spec.default for spec in specs['compensation_supervisor']}
        supervisor.update(sections.get('compensation_supervisor', {}))
        supervisor.update(options.parameters.get('compensation_supervisor', {}))
        options = dataclasses.replace(options, strategy=supervisor['strategy'])
    plant = {**sections.get('plant_simulator', {}),
             **options.parameters.get('plant_simulator', {})}
    duration = options.duration if options.duration is not None else float(
        plant.get('duration', 0.0))
    if not duration > 0:
        raise ValueError('the run needs a duration > 0 s (--duration or the scenario)')
    check_trajectory({**sections.get('leader_position_controller', {}),
                      **options.parameters.get('leader_position_controller', {})},
                     duration, plant)
    period = run_control_period(options, plant)
    # what the starter sets itself, and where a problem with it comes from
    starter = {'control_period': period, 'duration': duration}
    where = '' if options.control_period is None else f'--rate {1.0 / period:g} Hz: '
    problems = [line for node in specs if node not in REAL_CELL_NODES
                for line in check_values(node, {}, specs[node], where, {
                    **sections.get(node, {}), **options.parameters.get(node, {}),
                    **starter})]
    if problems:
        raise ScenarioError('\n'.join(problems))
    check_outputs(options)
    return options, scenario, duration, period


def check_outputs(options: RunOptions) -> None:
    """Refuse a report or bag folder the run could not write, in one line naming it.

    A bag folder that exists and holds anything is refused unless ``overwrite`` (rosbag2
    writes a new bag only); it is then replaced by prepare_outputs.
    """
    report = options.report
    _check_folder(report, f'--report {report}')
    bag = options.bag
    if bag is None:
        return
    said = f'--bag {bag}' if bag != report / 'run' else f'the bag folder {bag}'
    if bag.suffix == '.mcap':           # a bag file of its own (bag.bag_layout), not a folder
        if bag.exists() and not options.overwrite:
            raise ValueError(f'{said}: the file exists: give another path, or --overwrite '
                             'to replace it')
        _check_folder(bag.parent, said)
        return
    if bag.exists() and not bag.is_dir():
        raise ValueError(f'{said}: a file, not a bag folder')
    if _inside(report, bag):
        raise ValueError(f'{said}: holds the report folder {report}: give the bag its own')
    if bag.is_dir() and any(bag.iterdir()) and not options.overwrite:
        raise ValueError(f'{said}: the folder exists and is not empty (an earlier bag?): '
                         'give another path, or --overwrite to replace it')
    _check_folder(bag, said)


def prepare_outputs(options: RunOptions) -> None:
    """Create the report and bag folders, the bag's empty (replaced: check_outputs said so).

    What the file system still refuses (a read-only one; root passes os.access) is a
    ValueError in one line.
    """
    folders = [(options.report, f'--report {options.report}')]
    bag = options.bag
    if bag is not None:
        folder = bag.parent if bag.suffix == '.mcap' else bag
        folders.append((folder, f'--bag {bag}' if bag != options.report / 'run'
                        else f'the bag folder {bag}'))
        if bag.suffix == '.mcap':
            bag.unlink(missing_ok=True)
        elif bag.is_dir() and any(bag.iterdir()):
            shutil.rmtree(bag)
    for folder, said in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ValueError(f'{said}: cannot create the folder: {error.strerror}') from None


def _check_folder(folder: Path, said: str) -> None:
    """Refuse ``folder`` if it, or what it would be created in, is not a writable folder."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = '' if existing == folder else f'{existing} '
        raise ValueError(f'{said}: {where}is a file, not a folder')
    if not os.access(existing, os.W_OK | os.X_OK):
        where = '' if existing == folder else f' ({existing})'
        raise ValueError(f'{said}: not writable{where}: permission denied')


def _inside(folder: Path, outer: Path) -> bool:
    """Whether ``folder`` is ``outer`` or inside it."""
    folder, outer = folder.absolute(), outer.absolute()
    return folder == outer or outer in folder.parents


def check_namespace(namespace: str) -> None:
    """Refuse a namespace ROS would not take, saying why (rclpy's own check)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as error:
        reason = str(error).splitlines()[0].rstrip(':')
        raise ValueError(f'--namespace {namespace!r}: {reason}') from None


def check_trajectory(section: Mapping[str, Any], duration: float,
                     plant: Mapping[str, Any]) -> None:
    """Refuse a run the leader's trajectory cannot make safely (trajectory.check_leader_path).

    Its joint limits are checked while the plant stops there (``safety_joint_limits``).
    """
    from dualarm_control.config import resolve, role_arm
    from dualarm_control.position_control import LEADER_PARAMETERS
    from dualarm_control.trajectory import check_leader_path, trajectory_from_parameters
    from dualarm_sim.safety import SafetyLimits

    values = resolve(LEADER_PARAMETERS, {k: v for k, v in section.items()
                                         if k not in ('use_sim_time',)})
    stops = plant.get('safety_joint_limits', SafetyLimits().joint_limits)
    check_leader_path(trajectory_from_parameters(values), float(values['trajectory_start']),
                      duration, role_arm(values, 'leader').position_limits if stops else None)


def run_control_period(options: RunOptions, plant: Mapping) -> float:
    """Return the run's control period [s].

    The option's; else the scenario plant's; else, for five processes in real time,
    REALTIME_PROCESSES_PERIOD (the rate they keep on this machine); else 1 ms.
    """
    if options.control_period is not None:
        return float(options.control_period)
    if 'control_period' in plant:
        return float(plant['control_period'])
    if options.realtime and not options.composed:
        return REALTIME_PROCESSES_PERIOD
    return DEFAULT_CONTROL_PERIOD
