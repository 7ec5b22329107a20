"""report.json is what docs/report.md says: every field documented, every documented field there.

One lockstep and one realtime run (composed, short), each report's fields against the
document's tables both ways; enums by name; the parameters each node ran with are in the
report and in the bag, and the bag scripts take them from there by default.
"""

import json
from pathlib import Path
import re
import subprocess
import sys

import pytest

from dualarm_sim.bringup.bag import read_run
from dualarm_sim.scenario_check import REAL_CELL_NODES, node_parameters

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / 'docs' / 'report.md'
OBJECTS = ('verdict', 'record', 'cpu', 'rate_plan', 'load_estimate', 'load_estimate_error',
           'realtime')


def documented() -> dict[str, set[str]]:
    """Return the documented fields: '' -> top-level names, object -> its fields."""
    fields: dict[str, set[str]] = {'': set()}
    for name in re.findall(r'^\| `([a-z0-9_.]+)` \|', DOC.read_text(), flags=re.MULTILINE):
        parent, _, child = name.rpartition('.')
        fields.setdefault(parent, set()).add(child)
    return fields


@pytest.fixture(scope='module', params=['lockstep', 'realtime'])
def run(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(request.param)
    # --keep-rate: the report's fields are the matter here, not whether this machine keeps
    # the rate now (the rate check has its own tests); a run late in places is degraded
    extra = ['--realtime', '--keep-rate'] if request.param == 'realtime' else []
    result = subprocess.run(
        [sys.executable, str(ROOT / 'scripts' / 'run_cell.py'), '--composed', '--duration',
         '0.3', '--report', str(folder), '-p', 'plant_simulator.load_mass:=7.5', *extra],
        capture_output=True, text=True, timeout=300)
    assert result.returncode in (0, 3), result.stdout + result.stderr
    return request.param, folder, json.loads((folder / 'report.json').read_text())


def test_every_field_of_the_report_is_documented_and_every_documented_one_is_there(run):
    mode, _, report = run
    fields = documented()
    assert set(report) == fields['']
    for name in OBJECTS:
        if report[name] is not None:
            assert set(report[name]) == fields[name], name
    assert (report['realtime'] is not None) == (mode == 'realtime')
    assert report['clock_mode'] == mode


def test_enums_are_names(run):
    _, _, report = run
    assert report['verdict']['verdict'] in ('within_bounds', 'degraded', 'protective_stop',
                                            'failed', 'interrupted')
    assert report['load_estimate']['status'] in ('collecting', 'converged', 'ill_conditioned',
                                                 'frozen', 'inconsistent')
    assert report['load_truth']['status'] == 'ground_truth'


def test_the_run_says_what_each_node_ran_with_in_the_report_and_in_the_bag(run):
    mode, folder, report = run
    parameters = report['parameters']
    run_nodes = {n: s for n, s in node_parameters().items() if n not in REAL_CELL_NODES}
    assert set(parameters) == set(run_nodes)
    for node, specs in run_nodes.items():
        assert set(parameters[node]) == {spec.name for spec in specs}, node
    assert parameters['plant_simulator']['load_mass'] == 7.5                    # the -p
    assert parameters['plant_simulator']['clock_mode'] == mode                  # the starter
    assert parameters['compensation_supervisor']['strategy'] == report['strategy']
    assert parameters['load_estimator']['wrench_delay_periods'] == 0.5          # the scenario
    assert parameters['leader_position_controller']['control_period'] == \
        report['control_period_s']
    recorded = read_run(folder / 'run')
    assert recorded['parameters'] == parameters
    assert recorded['scenario'] == report['scenario'] and recorded['strategy'] == \
        report['strategy']
    assert recorded['scenario_text'] == Path(report['scenario']).read_text()


def test_the_bag_scripts_take_the_recorded_parameters_by_default(run):
    mode, folder, report = run
    if mode != 'lockstep':
        pytest.skip('one run is enough')
    def script(name, output):
        result = subprocess.run([sys.executable, str(ROOT / 'scripts' / name),
                                 str(folder / 'run'), '--json', str(folder / output)],
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stdout + result.stderr
        return result.stderr, json.loads((folder / output).read_text())

    said, offline = script('estimate_from_bag.py', 'e.json')
    assert "the live node's parameters, from the bag" in said
    assert offline['live']['offline_at_same_stamp']
    assert offline['live']['max_parameter_difference'] == 0.0
    said, replayed = script('replay_strategies.py', 'r.json')
    assert "the live supervisor's parameters, from the bag" in said
    assert replayed['recorded_strategy'] == report['strategy']
    assert replayed['recorded_strategy_agreement']['max_difference'] == 0.0
