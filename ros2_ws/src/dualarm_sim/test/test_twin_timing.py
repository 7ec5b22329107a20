"""The twin in real time: the graph's laws under its measured timing (dualarm_sim/timing.py).

The model shipped in dualarm_sim/timing_models/processes_250hz.json was fitted from five-
process ``run_cell.py --realtime`` runs on this project's 2-core machines (its ``source``
says which). The twin under it must give lockstep's figures within the margin's
tolerances (dualarm_sim/margin.py) and the same verdict, for every scenario and strategy;
far later answers than measured must end in the protective stop, not in a thrown load.
"""

import numpy as np
import pytest

from dualarm_sim.bringup.starter.install_paths import scenario_path
from dualarm_sim.closed_loop import run_scenario, scenario_values
from dualarm_sim.margin import figures, holds
from dualarm_sim.timing import Distribution, TimingModel, TimingRecord, fit, fitted_model

PERIOD = 0.004
DURATION = {'paper_section4': 3.9, 'lift_and_carry': 3.9, 'heavy_gravity': 3.9,
            'ur5_pair': 3.0}


@pytest.fixture(scope='module')
def model():
    return fitted_model('processes_250hz')


def test_with_every_answer_at_once_the_realtime_twin_is_lockstep_to_the_bit():
    values = scenario_values(scenario_path('paper_section4'))
    for period in (0.001, PERIOD):
        lockstep = run_scenario(values, 1.0, control_period=period)
        realtime = run_scenario(values, 1.0, control_period=period,
                                timing=TimingModel.zero(period))
        for key in ('leader_torque_over_limit_max', 'leader_position_error_max_m',
                    'follower_torque_over_limit_max', 'late', 'missing', 'steps_at_limit'):
            assert realtime[key] == lockstep[key], key
        assert realtime['late'] == {'leader': 0, 'follower': 0}


def test_a_model_is_fitted_from_what_a_plant_measured_and_keeps_through_json():
    record = TimingRecord(200)
    rng = np.random.default_rng(3)
    for k in range(200):
        published = k * PERIOD
        record.note('published', k, published)
        record.note('leader', k, published + rng.uniform(1e-3, 2e-3))
        if k % 10:                                   # a tenth of the follower's lost
            record.note('follower', k, published + 1.5e-3)
        record.note('tracking', k, published + 1.6e-3)
        record.note('supervisor', k, published + 2.6e-3)
    status = {'control_period': PERIOD, 'timing': record.status(np.full(199, PERIOD))}
    model = fit([status, status], 'synthetic')
    assert model.control_period == PERIOD and model.source == 'synthetic'
    assert 1e-3 <= model.leader.percentile(1) < model.leader.percentile(99) <= 2e-3
    assert model.follower.percentile(50) == pytest.approx(1.5e-3)
    assert model.supervisor.percentile(50) == pytest.approx(1e-3)
    assert model.lost['follower'] == pytest.approx(20 / 199) and model.lost['leader'] == 0
    assert TimingModel.from_json(model.to_json()) == model
    assert model.scaled(3.0).leader.percentile(99) == pytest.approx(
        3.0 * model.leader.percentile(99))


def test_a_schedule_is_causal(model):
    schedule = model.schedule(2000, seed=5)
    assert np.all(np.diff(schedule.published) > 0)
    for node in ('leader', 'follower', 'supervisor'):
        answered = np.isfinite(schedule.answer[node])
        assert np.all(schedule.read[node][answered] <= schedule.answer[node][answered])
        assert np.all(schedule.read[node][answered] >= schedule.published[answered])
    assert np.all(schedule.answer['supervisor'] >= schedule.answer['leader'])


@pytest.mark.parametrize('scenario', sorted(DURATION))
@pytest.mark.parametrize('strategy', ['none', 'force_compensation', 'load_estimation'])
def test_under_the_graphs_timing_the_twin_keeps_locksteps_figures(model, scenario, strategy):
    values = scenario_values(scenario_path(scenario))
    duration = DURATION[scenario]
    lockstep = figures(run_scenario(values, duration, strategy, control_period=PERIOD))
    realtime = figures(run_scenario(values, duration, strategy, control_period=PERIOD,
                                    timing=model, seed=1))
    assert holds(realtime, lockstep), (realtime, lockstep)
    assert sum(realtime['late'].values()) > 0            # the timing did act


def test_a_run_holds_unless_it_is_worse_than_lockstep():
    reference = {'ratio': 0.7, 'eps_m': 2e-4, 'verdict': 'degraded'}
    assert holds({'ratio': 0.5, 'eps_m': 1e-4, 'verdict': 'degraded'}, reference)
    assert holds({'ratio': 0.76, 'eps_m': 2.3e-4, 'verdict': 'degraded'}, reference)
    assert not holds({'ratio': 0.78, 'eps_m': 2e-4, 'verdict': 'degraded'}, reference)
    assert not holds({'ratio': 0.7, 'eps_m': 2.5e-4, 'verdict': 'degraded'}, reference)
    assert not holds({'ratio': 0.5, 'eps_m': 1e-4, 'verdict': 'within_bounds'}, reference)


def test_answers_far_later_than_measured_end_in_the_protective_stop(model):
    values = scenario_values(scenario_path('lift_and_carry'))
    summary = run_scenario(values, strategy='force_compensation', control_period=PERIOD,
                           timing=model.scaled(8.0))
    stop = summary['protective_stop']
    assert stop is not None and summary['verdict']['verdict'] == 'protective_stop'
    assert stop['time_s'] < 3.0
    # the figures stop at the stop: what the cell did, not what a held chain is asked
    assert summary['leader_position_error_max_m'] < 0.02


def test_a_distribution_is_sampled_by_its_quantiles():
    distribution = Distribution.of(np.linspace(1.0, 2.0, 1001))
    draws = distribution.sample(np.random.default_rng(0), 20000)
    assert 1.0 <= draws.min() and draws.max() <= 2.0
    assert np.median(draws) == pytest.approx(1.5, abs=0.02)
    assert Distribution.of([np.nan, np.inf]) == Distribution()
