"""Issue 19's bound with gravity, as the scenarios run: a cell meets its load and carries it.

Each gravity scenario starts with the load on a fixture that lets go within 0.5 s. Under
Strategies 2 and 1, with the scenario's own settings (the wrists' measured weight fed
forward: ``measured_gravity``), the leader's error eps stays within 3 delta from the first step and
within delta once the load is known, and no drive is asked past its limit: in lockstep (the
graph's own runs, to the bit) and under the 250 Hz graph's measured timing (the twin's
model of five processes).
"""

import pytest

from dualarm_control.position_control import DELTA_PAPER
from dualarm_control.verdict import DELTA_TOLERANCE
from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.timing import fitted_model

CASES = [(scenario, strategy) for scenario in ('lift_and_carry', 'heavy_gravity', 'ur5_pair')
         for strategy in ('force_compensation', 'load_estimation')]


def assert_within_the_bound(summary, strategy):
    assert summary['protective_stop'] is None
    assert summary['leader_position_error_max_m'] <= 3 * DELTA_PAPER
    assert summary['leader_torque_over_limit_max'] <= 1.0
    assert summary['follower_torque_over_limit_max'] <= 1.0
    assert summary['steps_at_limit'] == {'leader': 0, 'follower': 0}
    if strategy == 'load_estimation' and summary['load_known_at_s'] is not None:
        assert summary['leader_position_error_max_m_load_known'] <= (
            (1 + DELTA_TOLERANCE) * DELTA_PAPER)


@pytest.mark.parametrize(('scenario', 'strategy'), CASES)
def test_in_lockstep_the_load_is_met_and_carried_within_three_delta(scenario, strategy):
    summary = run_scenario(scenario_values(scenario_path(scenario)), strategy=strategy)
    assert_within_the_bound(summary, strategy)
    if strategy == 'load_estimation':
        assert summary['load_known_at_s'] is not None


@pytest.mark.parametrize(('scenario', 'strategy'), CASES)
def test_under_the_graph_s_timing_the_load_is_met_and_carried_within_three_delta(
        scenario, strategy):
    model = fitted_model('processes_250hz')
    summary = run_scenario(scenario_values(scenario_path(scenario)), strategy=strategy,
                           control_period=model.control_period, timing=model, seed=0)
    assert sum(summary['late'].values()) > 0                # the timing did act
    assert_within_the_bound(summary, strategy)

