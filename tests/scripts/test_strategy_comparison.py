"""The strategies' comparison (scripts/compare_strategies.py) is current.

The README's and docs/strategies.md's tables are the ones docs/strategies.json renders to,
and rows of the JSON recomputed now in the twin give the same figures: a change of a law,
a scenario or a default that moves them fails here until the script is run again. The same
for the MuJoCo plant's rows (docs/strategies_mujoco.json, docs/physics.md), with the table
of the figures where the two physics part.
"""

import json
from pathlib import Path

import pytest

from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.comparison import (
    DIFFERENCES,
    SCENARIOS,
    STRATEGIES,
    Row,
    compare,
    difference_table,
    differences,
    markers,
    table,
)

ROOT = Path(__file__).resolve().parents[2]
JSON = ROOT / 'docs' / 'strategies.json'
MUJOCO_JSON = ROOT / 'docs' / 'strategies_mujoco.json'
BEGIN, END = markers()
MUJOCO = markers('mujoco')
# the cheapest row of each kind: the baseline with gravity, Strategy 2 with the measured
# weight, the paper's Strategy 2, Strategy 1
RECOMPUTED = (('lift_and_carry', 'wrench_feedforward'), ('heavy_gravity', 'force_compensation'),
              ('paper_section4', 'force_compensation'), ('light_load', 'load_estimation'))


def _rows(path: Path = JSON) -> list[Row]:
    return [Row(**row) for row in json.loads(path.read_text())]


def _between(path: Path, begin: str = BEGIN, end: str = END) -> str:
    text = path.read_text()
    start = text.index('\n', text.index(begin)) + 1
    return text[start:text.index(end)]


def test_the_json_holds_every_scenario_under_every_strategy():
    assert [(r.scenario, r.strategy) for r in _rows()] == [
        (s, st) for s in SCENARIOS for st in STRATEGIES]


@pytest.mark.parametrize('document', ['README.md', 'docs/strategies.md'])
def test_the_documents_show_the_json_s_table(document):
    assert _between(ROOT / document) == table(_rows())


@pytest.mark.parametrize(('scenario', 'strategy'), RECOMPUTED)
def test_a_row_recomputed_now_gives_the_json_s_figures(scenario, strategy):
    stored = next(r for r in _rows() if (r.scenario, r.strategy) == (scenario, strategy))
    now, _ = compare(scenario, strategy, scenario_path(scenario))
    for name, value in now.as_dict().items():
        if isinstance(value, float):
            assert value == pytest.approx(getattr(stored, name), rel=1e-6, abs=1e-12), name
        else:
            assert value == getattr(stored, name), name


def test_the_mujoco_json_holds_every_scenario_under_every_strategy_on_mujoco():
    rows = _rows(MUJOCO_JSON)
    assert [(r.scenario, r.strategy) for r in rows] == [
        (s, st) for s in SCENARIOS for st in STRATEGIES]
    assert {r.physics for r in rows} == {'mujoco'}


def test_docs_physics_shows_the_mujoco_table_and_where_the_physics_part():
    physics = ROOT / 'docs' / 'physics.md'
    assert _between(physics, *MUJOCO) == table(_rows(MUJOCO_JSON))
    found = differences(_rows(), _rows(MUJOCO_JSON))
    assert _between(physics, *DIFFERENCES) == difference_table(found)
    # every path stays inside the arms' joint limits: the two physics agree to 10 %
    assert found == []


def test_a_mujoco_row_recomputed_now_gives_the_json_s_figures():
    stored = next(r for r in _rows(MUJOCO_JSON)
                  if (r.scenario, r.strategy) == ('paper_section4', 'force_compensation'))
    now, _ = compare('paper_section4', 'force_compensation', scenario_path('paper_section4'),
                     'mujoco')
    for name, value in now.as_dict().items():
        if isinstance(value, float):
            assert value == pytest.approx(getattr(stored, name), rel=1e-6, abs=1e-12), name
        else:
            assert value == getattr(stored, name), name
