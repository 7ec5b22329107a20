"""run_cell.py checks a scenario and its -p parameters before anything starts (issue 20, 1).

rclpy ignores a key that a node does not declare and kills a node given an integer for a
float: the starter refuses both first, in one line each, with the fix; a node that still
dies at start is reported by its FATAL line, not by a table of nan.
"""

import json
from pathlib import Path
import subprocess
import sys

import pytest

from dualarm_sim.scenario_check import (
    ScenarioError,
    node_section,
    parse_assignment,
    scenario_sections,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
SCENARIOS = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios'


def run_cell(*args, timeout=300):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def scenario(tmp_path, text):
    path = tmp_path / 'scenario.yaml'
    path.write_text(text)
    return path


@pytest.mark.parametrize(('text', 'expected'), [
    ('plant_simulator:\n  ros__parameters:\n    load_mas: 3.0\n',
     "plant_simulator: unknown parameter 'load_mas'; did you mean load_mass?"),
    ('leader_position_controller:\n  ros__parameters:\n    omgea: 40.0\n',
     "leader_position_controller: unknown parameter 'omgea'; did you mean omega?"),
    ('plant_simulater:\n  ros__parameters:\n    load_mass: 3.0\n',
     "unknown node section 'plant_simulater'; did you mean plant_simulator?"),
    ('plant_simulator:\n  ros__parameters:\n    load_mass: 3\n',
     'plant_simulator: load_mass: 3: a float parameter: write 3.0'),
    ('leader_position_controller:\n  ros__parameters:\n    gravity: [0, 0, -9.81]\n',
     'gravity: [0, 0, -9.81]: a list of floats: write [0.0, 0.0, -9.81]'),
    ('plant_simulator:\n  ros__parameters:\n    load_mass: -3.0\n',
     'load_mass: -3.0: is outside the accepted range'),
    ('compensation_supervisor:\n  ros__parameters:\n    strategy: force\n',
     "strategy: 'force': expected one of"),
    ('plant_simulator:\n  ros__parameters:\n    load_mass: [3.0\n',
     'not valid YAML (line 4, column 1)'),
])
def test_a_bad_scenario_is_refused_in_one_line_before_anything_starts(tmp_path, text,
                                                                      expected):
    report = tmp_path / 'report'
    result = run_cell('--scenario', scenario(tmp_path, text), '--report', report)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert lines[0].startswith('run_cell: ') and result.stdout == ''
    assert not report.exists()                      # nothing was started or written


def test_a_missing_file_and_a_bad_assignment_are_one_line_too(tmp_path):
    result = run_cell('--scenario', tmp_path / 'none.yaml')
    assert result.returncode == 1
    assert result.stderr.strip() == f'run_cell: scenario file not found: {tmp_path}/none.yaml'
    for assignment, expected in (
            ('plant_simulator.load_mas:=3.0', 'did you mean load_mass?'),
            ('plant_simulator.load_mass:=3', 'a float parameter: write 3.0'),
            ('plant.load_mass:=3.0', "unknown node 'plant'"),
            ('load_mass:=3.0', 'expected NODE.NAME:=VALUE'),
            ('plant_simulator.duration:=2.0', 'the starter sets duration; use --duration')):
        result = run_cell('-p', assignment, '--report', tmp_path / 'report')
        assert result.returncode == 1 and result.stderr.count('\n') == 1, result.stderr
        assert expected in result.stderr


def test_a_parameter_set_with_p_reaches_its_node(tmp_path):
    result = run_cell('-p', 'plant_simulator.load_mass:=3.0', '--duration', '0.2',
                      '--no-record', '--report', tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['load_truth']['mass_kg'] == 3.0       # the scenario's is 8 kg


def test_the_scenario_s_own_strategy_runs_unless_one_is_asked_for(tmp_path):
    assert node_section(SCENARIOS / 'lift_and_carry.yaml',
                                'compensation_supervisor')['strategy'] == 'load_estimation'
    result = run_cell('--scenario', 'lift_and_carry', '--duration', '0.1', '--no-record',
                      '--composed', '--report', tmp_path)
    assert result.returncode in (0, 3), result.stdout + result.stderr
    assert json.loads((tmp_path / 'report.json').read_text())['strategy'] == 'load_estimation'


def test_a_value_only_a_model_can_check_is_refused_before_any_node_starts(tmp_path):
    # a string the spec takes but no arm model has: the starter's twin builds each node's
    # core object from the same parameters before the start (step_cost.py) and says so in
    # one line; no node is started to find it out (before, the leader died at start)
    result = run_cell('-p', 'leader_position_controller.leader_arm:=nosucharm', '--duration',
                      '0.2',
                      '--no-record', '--report', tmp_path)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        "run_cell: parameter leader_arm = 'nosucharm': unknown arm 'nosucharm': expected "
        "puma560, "
        "one of ['panda', 'ur5'], or a path ending in .urdf"], result.stderr
    assert not list(tmp_path.glob('*.log')) and 'leader torque' not in result.stdout


def test_every_shipped_parameters_file_passes_and_floats_read_as_ros_reads_them(tmp_path):
    files = sorted(SCENARIOS.glob('*.yaml')) + [
        ROOT / 'ros2_ws' / 'src' / 'dualarm_sim' / 'config' / 'plant_simulator.yaml']
    for path in files:
        assert scenario_sections(path), path
    path = scenario(tmp_path, 'plant_simulator:\n  ros__parameters:\n    dt: 1e-3\n')
    assert scenario_sections(path)['plant_simulator']['dt'] == 0.001
    assert node_section(path, 'plant_simulator')['dt'] == 0.001
    assert parse_assignment('load_estimator.wrench_delay:=2e-3')[2] == 0.002
    with pytest.raises(ScenarioError, match='expected only ros__parameters'):
        scenario_sections(scenario(tmp_path, 'plant_simulator:\n  load_mass: 3.0\n'))


@pytest.mark.parametrize('script', ['estimate_from_bag.py', 'replay_strategies.py'])
def test_the_bag_scripts_check_their_parameters_files_the_same_way(tmp_path, script):
    bag = tmp_path / 'run.mcap'
    bag.write_bytes(b'')                               # refused before it is read
    path = scenario(tmp_path, 'load_estimator:\n  ros__parameters:\n    wrench_delai: 0.0\n')
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / script), str(bag),
                             '--params-file', str(path)], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    assert "unknown parameter 'wrench_delai'; did you mean wrench_delay?" in result.stderr


def test_the_cell_section_reaches_every_node_that_declares_its_keys(tmp_path):
    """``/**``: gravity to the plant, both controllers, the supervisor and the estimator;
    leader_torque_limits to the plant, the leader's controller and the supervisor (one name
    for the leader's limits in every node that models them); no one else gets either."""
    path = scenario(tmp_path, '/**/plant_simulator:\n  ros__parameters:\n    load_mass: 3.0\n'
                    '/**:\n  ros__parameters:\n    gravity: [0.0, 0.0, -1.0]\n'
                    '    leader_torque_limits: [1.0, 1.0, 1.0, 1.0, 1.0, 2.0]\n')
    sections = scenario_sections(path)
    takers = {node for node, values in sections.items() if 'gravity' in values}
    assert takers == {'plant_simulator', 'leader_position_controller',
                      'follower_force_controller', 'compensation_supervisor',
                      'load_estimator'}
    assert {node for node, values in sections.items()
            if 'leader_torque_limits' in values} == {'plant_simulator',
                                                     'leader_position_controller',
                                                     'compensation_supervisor'}
    assert sections['plant_simulator']['load_mass'] == 3.0
    assert node_section(path, 'load_estimator') == {'gravity': [0.0, 0.0, -1.0]}


@pytest.mark.parametrize(('text', 'expected'), [
    ('/**:\n  ros__parameters:\n    gravty: [0.0, 0.0, 0.0]\n',
     "/**: no node declares 'gravty'; did you mean gravity?"),
    ('/**/plant_simulator:\n  ros__parameters:\n    gravity: [0.0, 0.0, -9.81]\n'
     '/**:\n  ros__parameters:\n    gravity: [0.0, 0.0, 0.0]\n',
     'plant_simulator: gravity said in /** too: say each once'),
    ('/**:\n  ros__parameters:\n    gravity: [0, 0, 0]\n',
     'gravity: [0, 0, 0]: a list of floats'),
])
def test_a_bad_cell_section_is_refused_naming_what_is_wrong(tmp_path, text, expected):
    with pytest.raises(ScenarioError) as refused:
        scenario_sections(scenario(tmp_path, text))
    assert expected in str(refused.value), str(refused.value)


def test_the_cell_section_must_come_last(tmp_path):
    """rcl merges a command line's -p into the /** entry: with a node's section after it,
    that section would win over -p (a hand-started node's -p strategy:=... lost)."""
    path = scenario(tmp_path, '/**:\n  ros__parameters:\n    gravity: [0.0, 0.0, 0.0]\n'
                    '/**/plant_simulator:\n  ros__parameters:\n    load_mass: 3.0\n')
    with pytest.raises(ScenarioError, match='the /\\*\\* section must come last'):
        scenario_sections(path)
