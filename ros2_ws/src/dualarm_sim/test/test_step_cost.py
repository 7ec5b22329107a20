"""The rate check before a realtime run: a rate the machine keeps, or a slower one."""

import pytest

from dualarm_sim.bringup.starter import step_cost
from dualarm_sim.bringup.starter.step_cost import (
    GRAPH_OVERHEAD,
    LOAD_LIMIT,
    MIN_FREE_CORES,
    BusyWatch,
    free_cores,
    plan_rate,
    predicted_load,
    stepping_cpu,
    usable_cores,
)


@pytest.fixture
def two_cores(monkeypatch):
    monkeypatch.setattr(step_cost, 'usable_cores', lambda composed: 1 if composed else 2)


def test_the_load_is_the_twin_step_times_the_overhead_over_period_and_cores():
    load = predicted_load(0.5e-3, 0.004, composed=False, cores=2.0)
    assert load == pytest.approx(0.5e-3 * GRAPH_OVERHEAD['processes'] / (0.004 * 2))
    assert predicted_load(0.5e-3, 0.004, composed=True, cores=1.0) == pytest.approx(
        0.5e-3 * GRAPH_OVERHEAD['composed'] / 0.004)


def test_other_work_takes_cores_from_an_ordinary_user_not_from_real_time_priority(
        two_cores, monkeypatch):
    monkeypatch.setattr(step_cost.os, 'cpu_count', lambda: 2)
    assert free_cores(False, 0.0, privileged=False) == 2.0
    assert free_cores(False, 0.7, privileged=False) == pytest.approx(1.3)
    assert free_cores(False, 2.0, privileged=False) == MIN_FREE_CORES    # two busy loops
    assert free_cores(False, 2.0, privileged=True) == 2.0
    assert free_cores(True, 0.5, privileged=False) == 1.0                 # one thread
    # the ordinary user beside two busy processes: 250 Hz is lowered, not tried
    plan = plan_rate(0.3e-3, 0.004, 1e-3, 3.9, composed=False, requested=False, keep=False,
                     cores=free_cores(False, 2.0, privileged=False), busy_elsewhere=2.0)
    assert plan.refused and 'other work keeps 2.0 busy' in plan.message


def test_the_watch_sees_a_busy_process_beside_it():
    import subprocess
    import sys

    busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    try:
        watch = BusyWatch()
        seen = watch.busy_elsewhere()
    finally:
        busy.kill()
        busy.wait()
    assert 0.5 < seen <= 2.05, seen          # one core spinning (and whatever else runs)


def test_a_rate_the_machine_keeps_is_kept(two_cores):
    plan = plan_rate(0.3e-3, 0.004, 1e-3, 3.9, composed=False, requested=True, keep=False)
    assert plan.period == 0.004 and not plan.refused and plan.predicted_load <= LOAD_LIMIT


def test_the_default_rate_is_lowered_to_one_kept_that_divides_the_run(two_cores):
    # 250 Hz would take 94 % of the two cores; 200 Hz 75 %
    step = 0.94 * LOAD_LIMIT * 0.004 * 2 / GRAPH_OVERHEAD['processes'] / 0.8
    plan = plan_rate(step, 0.004, 1e-3, 3.9, composed=False, requested=False, keep=False)
    assert not plan.refused and plan.period == 0.005 and 'instead' in plan.message
    assert plan.predicted_load <= LOAD_LIMIT
    # 200 Hz is kept but 3.9 s + 1 ms is no whole number of its steps: refused
    assert plan_rate(step, 0.004, 1e-3, 3.901, composed=False, requested=False,
                     keep=False).refused


def test_no_rate_slower_than_the_laws_hold_is_offered(two_cores):
    # the slow hour of the issue: the twin's step 3.2 ms; 100 Hz would be kept, but the
    # laws' gains end the paper's run in a protective stop at 100 Hz: refused
    plan = plan_rate(3.2e-3, 0.004, 1e-3, 3.9, composed=False, requested=False, keep=False)
    assert plan.refused and 'no rate of 1000, 500, 250, 200 Hz is' in plan.message


def test_a_requested_rate_not_kept_is_refused_naming_one_that_is(two_cores):
    plan = plan_rate(0.5e-3, 0.001, 1e-3, 3.9, composed=False, requested=True, keep=False)
    assert plan.refused and plan.period == 0.001
    assert '--rate 250 is kept' in plan.message and '--keep-rate' in plan.message


def test_keep_rate_runs_as_asked_and_says_what_to_expect(two_cores):
    plan = plan_rate(0.5e-3, 0.001, 1e-3, 3.9, composed=False, requested=True, keep=True)
    assert not plan.refused and plan.period == 0.001 and 'expect late commands' in plan.message


def test_no_rate_kept_is_refused_even_as_default(two_cores):
    plan = plan_rate(1.0, 0.004, 1e-3, 3.9, composed=True, requested=False, keep=False)
    assert plan.refused and 'no rate of' in plan.message


def test_the_twin_times_a_step_of_the_scenario_here():
    from dualarm_sim.bringup.starter.install_paths import scenario_path

    values = step_cost.twin_values(scenario_path('paper_section4'),
                                   {'plant_simulator': {'load_mass': 3.0}})
    assert values['plant_simulator']['load_mass'] == 3.0
    assert step_cost.physics_dt(values) == 1e-3
    cost = step_cost.twin_step_cpu(values, 'force_compensation', 0.004, 100)
    assert 1e-6 < cost < 0.05
    peak = step_cost.twin_peak_step_cpu(values, 'force_compensation', 0.004, 3.9)
    assert 1e-6 < peak < 0.05


def test_the_graph_cpu_per_step_adds_up_over_its_processes():
    cpu = stepping_cpu({'a': 1.0, 'b': 2.0, 'gone': 0.0}, {'a': 1.5, 'b': 3.0}, 500, 2.0,
                       0.25e-3, composed=False)
    assert cpu['per_step_ms'] == pytest.approx({'a': 1.0, 'b': 2.0})
    assert cpu['graph_per_step_ms'] == pytest.approx(3.0)
    assert cpu['graph_over_twin'] == pytest.approx(12.0)
    assert cpu['usable_cores'] == usable_cores(False)
