"""What a run is asked for (RunOptions), checked and resolved before anything starts."""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualarm_control.exchange import DEFAULT_CONTROL_PERIOD
from dualarm_control.starter.install_paths import scenario_path
from dualarm_control.supervisor import STRATEGIES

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
    composed: bool = False           # every node in this process, on one executor
    realtime: bool = False           # the plant on its wall-clock timer (clock_mode realtime)
    control_period: float | None = None   # [s] the exchange; None: the scenario's
    priorities: bool = True          # realtime: each process's class (nodes/scheduling.py)
    keep_rate: bool = False          # realtime: run at the rate even if predicted not kept
    namespace: str = '/'             # the cell's: its nodes, topics and service under it
    live: int | None = None          # the Foxglove live view's port (nodes/live_view.py)
    extra: dict[str, list[str]] = field(default_factory=dict)
    # run_cell.py -p NODE.NAME:=VALUE, checked (scenario_check.parse_assignment): by node
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)


def resolve_run(options: RunOptions) -> tuple[RunOptions, Path, float, float]:
    """Check a run's options and scenario; return the options, scenario, duration, period.

    Every section and key of the scenario and of the -p parameters is checked, and the
    leader's trajectory against the duration, before anything starts. The options come back
    with the strategy set (the scenario's own, else the default); duration and control
    period in seconds.
    """
    from dualarm_control.scenario_check import (
        ScenarioError,
        check_values,
        node_parameters,
        scenario_sections,
    )

    check_namespace(options.namespace)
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
                     duration)
    return options, scenario, duration, run_control_period(options, plant)


def check_namespace(namespace: str) -> None:
    """Refuse a namespace ROS would not take, saying why (rclpy's own check)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as error:
        reason = str(error).splitlines()[0].rstrip(':')
        raise ValueError(f'--namespace {namespace!r}: {reason}') from None


def check_trajectory(section: Mapping[str, Any], duration: float) -> None:
    """Refuse a run the leader's trajectory cannot make safely (trajectory.check_duration)."""
    from dualarm_control.config import resolve
    from dualarm_control.position_control import LEADER_PARAMETERS
    from dualarm_control.trajectory import check_duration, trajectory_from_parameters

    values = resolve(LEADER_PARAMETERS, {k: v for k, v in section.items()
                                         if k not in ('use_sim_time',)})
    check_duration(trajectory_from_parameters(values), float(values['trajectory_start']),
                   duration)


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
