"""What each node of the cell is started with: params files, the starter's values, remaps."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import json
from pathlib import Path

from dualarm_sim.bringup.starter.install_paths import executable, share
from dualarm_sim.bringup.starter.run_options import RunOptions
from dualarm_sim.scenario_check import CELL_NODES

# parameters by node that make a controller wait for another node's output of the previous
# step: lockstep only (in realtime nobody waits, the plant takes what has come)
# The wall-clock timeouts are fault detectors; in lockstep a loaded machine can stall a
# process for more than their 0.5 s default, and a timeout that fires there changes the
# run (measured: a default run on a machine running two more graphs answered without the
# supervisor 11 times). 5 s keeps a lockstep run a function of its inputs.
LOCKSTEP_WAITS = {
    'dualarm_control/follower_force_controller': ['wait_for_compensation:=true',
                                                  'compensation_timeout:=5.0',
                                                  'wrench_timeout:=5.0'],
    'dualarm_control/leader_position_controller': ['wait_for_feedforward:=true',
                                                   'feedforward_timeout:=5.0'],
}
# realtime: the loop nodes answer the newest state only and wait for nobody (exchange.py)
REALTIME_SETTINGS = {
    'dualarm_control/follower_force_controller': ['clock_mode:=realtime',
                                                  'wait_for_compensation:=false'],
    'dualarm_control/leader_position_controller': ['clock_mode:=realtime',
                                                   'wait_for_feedforward:=false'],
    'dualarm_control/compensation_supervisor': ['clock_mode:=realtime'],
}


def remaps(options: RunOptions) -> list[str]:
    """Return the remapping arguments that put every node into the cell's namespace.

    ``__ns`` moves the nodes and their relative names (every topic and service of the
    cell); ``/clock`` goes along (its plant's sim time, not another cell's). /diagnostics
    stays the graph's one topic, as diagnostic aggregators expect; each status is named by
    its node's full name.
    """
    if options.namespace == '/':
        return []
    return ['-r', f'__ns:={options.namespace}', '-r', '/clock:=clock']


def in_namespace(path: Path, options: RunOptions) -> Path:
    """Return a params file whose node sections reach the nodes in the cell's namespace.

    The cell's own files key their sections ``/**/plant_simulator:``, which reaches the node
    in any namespace. A bare ``plant_simulator:`` (a user's file) is for /plant_simulator
    only (rcl matches the fully qualified name): in /cell1 the copy in the report folder
    says ``/cell1/plant_simulator:``, every other line as it was. In the root namespace, or
    with no bare section: the file.
    """
    import re

    bare = re.compile(r'^([A-Za-z_][A-Za-z0-9_]*):', flags=re.MULTILINE)
    if options.namespace == '/' or not bare.search(Path(path).read_text()):
        return path
    target = options.report / 'namespaced' / Path(path).name
    target.parent.mkdir(exist_ok=True)
    target.write_text(bare.sub(rf'{options.namespace}/\1:', Path(path).read_text()))
    return target


def nodes_file(scenario: Path, options: RunOptions) -> Path:
    """Return the scenario as the starter's nodes take it: each node's own section.

    A scenario's cell section (``/**``) reaches every node through rcl as well; but rcl
    merges a command line's ``-p NAME:=VALUE`` into that same entry, which a file's node
    section after it would win over, and a later params file's node section loses to it.
    So the starter gives its nodes the scenario with the cell's keys written into each
    node's section (scenario_check.scenario_sections: the values the checks and the twin
    use), in ``scenario_nodes.yaml`` of the report folder; a scenario without a cell
    section is passed as it is.
    """
    import yaml

    from dualarm_sim.scenario_check import CELL_SECTION, read_yaml, scenario_sections

    content = read_yaml(scenario)
    if not isinstance(content, dict) or CELL_SECTION not in map(str, content):
        return scenario
    class NoAliases(yaml.SafeDumper):      # rcl's parser refuses YAML aliases
        def ignore_aliases(self, data):
            return True

    target = options.report / 'scenario_nodes.yaml'
    target.write_text(yaml.dump(
        {f'/**/{node}': {'ros__parameters': values}
         for node, values in scenario_sections(scenario).items()},
        Dumper=NoAliases, sort_keys=False, default_flow_style=None))
    return target


def starter_overrides(options: RunOptions, duration: float,
                      period: float) -> dict[str, list[str]]:
    """Return the parameters the starter sets, by package/node, over the scenario's."""
    clock_mode = 'realtime' if options.realtime else 'lockstep'
    overrides = {
        'dualarm_control/compensation_supervisor': [f'strategy:={options.strategy}'],
        'dualarm_sim/plant_simulator': ['autostart:=false', f'duration:={duration}',
                                        f'clock_mode:={clock_mode}'],
    }
    for package, node in CELL_NODES:        # every node runs at the run's one period
        overrides.setdefault(f'{package}/{node}', []).append(f'control_period:={period!r}')
    for node, values in (REALTIME_SETTINGS if options.realtime else LOCKSTEP_WAITS).items():
        overrides.setdefault(node, []).extend(values)
    if options.realtime and not options.composed:
        # the plant also times the supervisor's answers (its /sim/status timing); composed,
        # where they come within the step, the probe's serialization would cost the step
        overrides['dualarm_sim/plant_simulator'].append('timing_probe:=true')
    return overrides


def describe_run(options: RunOptions, scenario: Path,
                 overrides: Mapping[str, list[str]]) -> Path:
    """Write what the run is (scenario, strategy, each node's resolved parameters) as JSON.

    ``run_parameters.json`` in the report folder: the recorder puts it into the bag
    (bag.BagWriter.add_run), the report takes its ``parameters``.
    """
    from dualarm_sim.scenario_check import assignment_values, resolved_parameters

    files = {node: ([share('dualarm_sim', 'config', 'plant_simulator.yaml')]
                    if node == 'plant_simulator' else []) + [scenario] for _, node in CELL_NODES}
    starter = {key.split('/')[-1]: assignment_values(values) for key, values in
               overrides.items()}
    for node, values in options.extra.items():
        starter.setdefault(node, {}).update(assignment_values(values))
    run = {'scenario': str(scenario), 'strategy': options.strategy,
           'clock_mode': 'realtime' if options.realtime else 'lockstep',
           'namespace': options.namespace,
           'parameters': resolved_parameters(files, options.parameters, starter)}
    path = options.report / 'run_parameters.json'
    path.write_text(json.dumps({'run': run, 'scenario_text': Path(scenario).read_text()},
                               indent=1) + '\n')
    return path


def parameters_file(options: RunOptions) -> Path | None:
    """Write the -p parameters as a parameters file in the report folder (None: none)."""
    if not options.parameters:
        return None
    import yaml

    path = options.report / 'parameters.yaml'
    path.write_text(yaml.safe_dump({f'/**/{node}': {'ros__parameters': values}
                                    for node, values in options.parameters.items()}))
    return path


@dataclass(frozen=True)
class RunFiles:
    """The params files as the nodes read them, and the run's description."""

    plant_defaults: Path        # the plant's own defaults (config/plant_simulator.yaml)
    scenario: Path
    given: Path | None          # the -p parameters (None: none)
    described: Path             # run_parameters.json (describe_run)


def write_run_files(options: RunOptions, scenario: Path,
                    overrides: Mapping[str, list[str]]) -> RunFiles:
    """Write the run's files into the report folder; return them as the nodes read them.

    The -p parameters' file, the run's description and, in a namespace, the params files
    addressed to its nodes (in_namespace).
    """
    given = parameters_file(options)              # -p NODE.NAME:=VALUE, after the scenario
    described = describe_run(options, scenario, overrides)   # into the bag and the report
    # the params files as the nodes read them: in a namespace, addressed to its nodes
    plant_defaults = in_namespace(share('dualarm_sim', 'config', 'plant_simulator.yaml'),
                                  options)
    scenario_file = in_namespace(nodes_file(scenario, options), options)
    given = in_namespace(given, options) if given is not None else None
    return RunFiles(plant_defaults, scenario_file, given, described)


def composed_arguments(options: RunOptions, files: RunFiles,
                       overrides: Mapping[str, list[str]]) -> list[str]:
    """Return the ROS arguments of the one process of a composed run (rclpy.init's)."""
    # one process: the params files and overrides go to every node of the context;
    # each node picks its own section and the parameters it declares
    args = ['--ros-args', '--params-file', str(files.plant_defaults),
            '--params-file', str(files.scenario)] + (
                ['--params-file', str(files.given)] if files.given else []) + remaps(options)
    for override in sum(overrides.values(), []):
        args += ['-p', override]
    return args


def node_command(options: RunOptions, files: RunFiles, overrides: Mapping[str, list[str]],
                 package: str, node: str) -> list[str]:
    """Return the command line of one node's process, as `ros2 run` with its ROS arguments."""
    paths = [files.plant_defaults] if node == 'plant_simulator' else []
    paths.append(files.scenario)
    if files.given is not None and node in options.parameters:
        paths.append(files.given)
    args = [str(executable(package, node)), '--ros-args', *remaps(options)]
    for path in paths:
        args += ['--params-file', str(path)]
    for override in overrides.get(f'{package}/{node}', []) + options.extra.get(node, []):
        args += ['-p', override]
    return args


def recorder_command(options: RunOptions, files: RunFiles) -> list[str]:
    """Return the command line of the bag recorder's process."""
    return [str(executable('dualarm_sim', 'bag_recorder')), '--ros-args',
            '-p', f'path:={options.bag}', '-p', f'run_file:={files.described}'] + remaps(options)


def live_view_command(options: RunOptions) -> list[str]:
    """Return the command line of the Foxglove live view's process."""
    return [str(executable('dualarm_sim', 'live_view')),
            '--ros-args', '-p', f'port:={options.live}', *remaps(options)]
