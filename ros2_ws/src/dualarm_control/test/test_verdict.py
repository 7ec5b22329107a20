"""A run's verdict over its record and its timing: never within bounds when either fails."""

import pytest

from dualarm_control.verdict import (
    EXIT_CODES,
    LATE_LIMIT,
    RATE_TOLERANCE,
    record_reason,
    run_verdict,
)

DELTA = 1e-4
CALM = dict(eps_max=0.5e-4, delta=DELTA, torque_ratio_max=0.5,
            steps_at_limit={'leader': 0, 'follower': 0})


def timing(achieved=250.0, leader=0.0, follower=0.0):
    return {'target_rate_hz': 250.0, 'achieved_rate_hz': achieved,
            'missed_fraction': {'leader': leader, 'follower': follower}}


def test_a_whole_record_on_time_is_within_bounds():
    verdict = run_verdict(**CALM, record={'steps': 975, 'answered': 975, 'ticked': 975},
                          timing=timing())
    assert verdict['verdict'] == 'within_bounds' and verdict['reasons'] == []
    assert verdict['incomplete'] is None and verdict['timing_reasons'] == []


def test_a_record_that_lacks_answered_steps_is_incomplete_and_degraded():
    record = {'steps': 474, 'answered': 975, 'ticked': 975}
    verdict = run_verdict(**CALM, record=record)
    assert verdict['verdict'] == 'degraded'
    assert verdict['incomplete'].startswith('incomplete: 474 of 975 steps')
    assert verdict['reasons'] == [verdict['incomplete']]


def test_steps_the_leader_never_answered_are_not_a_gap_in_the_record():
    # realtime: the leader took a newer state; the plant counted those steps late
    assert record_reason({'steps': 939, 'answered': 939, 'ticked': 975}) is None


@pytest.mark.parametrize('achieved, leader, follower, expected', [
    (250.0 * (1 - RATE_TOLERANCE) + 0.1, LATE_LIMIT, 0.0, []),
    (250.0 * (1 - RATE_TOLERANCE) - 0.1, 0.0, 0.0, ['rate 245 Hz of 250 Hz']),
    (250.0, 0.0, LATE_LIMIT + 1e-3, ['late commands follower 5.1 %']),
    (191.0, 0.37, 0.92, ['rate 191 Hz of 250 Hz', 'late commands leader 37.0 %, follower 92.0 %']),
])
def test_a_realtime_run_that_misses_its_rate_or_answers_late_is_degraded(
        achieved, leader, follower, expected):
    verdict = run_verdict(**CALM, timing=timing(achieved, leader, follower))
    assert len(verdict['timing_reasons']) == len(expected)
    for reason, start in zip(verdict['timing_reasons'], expected, strict=True):
        assert reason.startswith(start), reason
    assert verdict['verdict'] == ('degraded' if expected else 'within_bounds')
    assert verdict['reasons'] == verdict['timing_reasons']


def test_a_failure_or_a_stop_keeps_its_own_verdict():
    late = timing(100.0, 0.5, 0.5)
    incomplete = {'steps': 1, 'answered': 10, 'ticked': 10}
    failed = run_verdict(**CALM, failure='nodes died', record=incomplete, timing=late)
    assert failed['verdict'] == 'failed' and failed['reasons'] == ['nodes died']
    assert failed['incomplete'] and failed['timing_reasons']      # still said
    stop = {'time_s': 1.0, 'reason': 'follower drives were asked for their torque limit'}
    stopped = run_verdict(**CALM, protective_stop=stop, timing=late)
    assert stopped['verdict'] == 'protective_stop'


def test_the_twin_verdict_has_no_record_or_timing_keys():
    assert 'incomplete' not in run_verdict(**CALM)


def test_a_run_a_stop_signal_ended_is_interrupted_with_what_it_showed_so_far():
    calm = run_verdict(**CALM, interrupted='stopped by SIGINT after 12 steps')
    assert calm['verdict'] == 'interrupted' and EXIT_CODES['interrupted'] == 130
    assert calm['reasons'] == ['stopped by SIGINT after 12 steps']
    far = run_verdict(**dict(CALM, eps_max=2.0 * CALM['delta']), time_past_bound=0.1,
                      interrupted='stopped by SIGTERM after 400 steps')
    assert far['verdict'] == 'interrupted'
    assert far['reasons'][0] == 'stopped by SIGTERM after 400 steps'
    assert far['reasons'][1].startswith('eps max 2.00 delta')
    # a failure or a protective stop before the signal keeps its own verdict
    assert run_verdict(**CALM, failure='nodes died', interrupted='stopped by SIGINT after '
                       '1 steps')['verdict'] == 'failed'
    stop = {'time_s': 1.0, 'reason': 'leader error past its safety bound'}
    assert run_verdict(**CALM, protective_stop=stop, interrupted='stopped by SIGINT after '
                       '250 steps')['verdict'] == 'protective_stop'
