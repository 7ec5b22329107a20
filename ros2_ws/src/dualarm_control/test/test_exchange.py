"""The exchange protocol (dualarm_control/exchange.py): which inputs a step uses."""

import pytest

from dualarm_control.exchange import (
    CommandChoice,
    LockstepGate,
    PreviousStepInput,
    StampJoin,
    StepPeriod,
    substeps,
    to_nanoseconds,
)

MS = 1_000_000


def test_a_step_spans_the_time_since_the_last_one_and_lockstep_gets_the_period_bit_for_bit():
    for period in (1e-3, 2e-3, 4e-3):
        clock = StepPeriod(period)
        assert clock.advance(0) == period                       # the first: nominal
        step = to_nanoseconds(period)
        assert clock.advance(step) == period                    # the same bits as the
        assert clock.advance(2 * step) == period                # parameter's value
        assert clock.advance(4 * step) == 2 * period            # a state dropped
        assert clock.advance(4 * step) == period                # a state sent again
        clock.reset()
        assert clock.advance(9 * step) == period


def test_the_control_period_is_a_whole_number_of_physics_steps():
    assert substeps(1e-3, 1e-3) == 1
    assert substeps(4e-3, 1e-3) == 4
    assert substeps(1.0 / 250.0, 1e-3) == 4
    for bad in (2.5e-3, 0.5e-3):
        with pytest.raises(ValueError, match='whole number'):
            substeps(bad, 1e-3)


def test_lockstep_waits_for_the_previous_step_then_answers_without_it_once_timed_out():
    log = []
    wrench = PreviousStepInput(MS, timeout=0.5, wait=True, name='/w',
                               log=lambda level, text: log.append((level, text)))
    assert wrench.for_state(0, now=0.0) == (None, False)        # state 0: no step before
    wrench.add(0, 'w0', now=0.0)
    assert wrench.for_state(MS, now=0.1) == ('w0', False)
    assert wrench.for_state(2 * MS, now=0.2) == (None, True)    # waits for step 1
    assert wrench.for_state(2 * MS, now=0.6) == (None, True)
    assert wrench.for_state(2 * MS, now=0.71) == (None, False)  # 0.5 s: answered without
    assert wrench.lost and wrench.timeouts == 1 and log[-1][0] == 'warning'
    # lost: states are answered at once (w0 is too old to use) until an output comes
    assert wrench.for_state(3 * MS, now=0.72) == (None, False)
    wrench.add(2 * MS, 'w2', now=0.8)
    assert not wrench.lost and log[-1] == ('info', '/w is back: waiting for it again')
    assert wrench.for_state(3 * MS, now=0.85) == ('w2', False)
    assert wrench.for_state(4 * MS, now=0.9) == (None, True)    # waited for again


def test_realtime_takes_the_newest_fresh_output_older_than_the_state():
    wrench = PreviousStepInput(MS, timeout=0.5, wait=False)
    wrench.add(1 * MS, 'w1', now=0.0)
    wrench.add(3 * MS, 'w3', now=0.1)
    wrench.add(2 * MS, 'w2', now=0.2)            # came late: never newer than w3
    assert wrench.for_state(4 * MS, now=0.2) == ('w3', False)
    assert wrench.for_state(3 * MS, now=0.2) == ('w2', False)   # older than the state
    assert wrench.for_state(9 * MS, now=0.7) == (None, False)   # w3 is 0.6 s old


def test_a_join_steps_each_stamp_once_when_all_its_inputs_are_in():
    join = StampJoin(('a', 'b'))
    assert join.offer(0, 'a', 1) is None
    assert join.offer(MS, 'a', 2) is None
    assert join.offer(0, 'b', 3) == {'a': 1, 'b': 3}
    assert join.offer(0, 'b', 4) is None                        # stepped once
    assert join.offer(MS, 'b', 5) == {'a': 2, 'b': 5}           # lockstep: every stamp


def test_newest_only_drops_a_step_its_lead_input_has_passed():
    join = StampJoin(('state', 'tracking'), newest_only=True, lead='tracking')
    join.offer(0, 'state', 's0')
    join.offer(MS, 'state', 's1')           # a newer state does not make step 0 stale
    assert join.offer(0, 'tracking', 't0') == {'state': 's0', 'tracking': 't0'}
    join.offer(2 * MS, 'state', 's2')
    join.offer(3 * MS, 'tracking', 't3')    # the leader answered a newer state first
    assert join.offer(2 * MS, 'tracking', 't2') is None
    assert join.skipped == 1
    join.offer(3 * MS, 'state', 's3')
    assert join.stepped == 3 * MS


def test_the_plant_applies_each_arms_newest_command_and_says_if_it_was_late():
    choice = CommandChoice(('leader', 'follower'), timeout=0.1)
    assert choice.choose('leader', 0, now=0.0) == (None, 'missing', None)
    choice.offer('leader', 0, 'c0', now=0.001)
    assert choice.choose('leader', 0, now=0.004) == ('c0', 'on_time', 0)
    assert choice.choose('leader', 4 * MS, now=0.008) == ('c0', 'late', 0)
    choice.offer('leader', 8 * MS, 'c8', now=0.011)
    choice.offer('leader', 4 * MS, 'c4', now=0.012)   # late, and older: not taken
    assert choice.choose('leader', 8 * MS, now=0.012) == ('c8', 'on_time', 8 * MS)
    assert choice.choose('leader', 12 * MS, now=0.2)[1] == 'missing'   # 0.19 s old
    assert choice.choose('follower', 0, now=0.0)[1] == 'missing'


def test_lockstep_steps_once_both_commands_are_in_or_holds_a_silent_arm():
    gate = LockstepGate(('leader', 'follower'), timeout=2.0)
    gate.restart(now=0.0)
    assert gate.overdue(now=5.0) == []                  # not started: nothing is late
    assert gate.offer('leader', 0, 'l0', state_stamp=0) is False
    assert gate.offer('follower', 0, 'f0', state_stamp=0) is True
    assert gate.take(now=1.0) == {'leader': 'l0', 'follower': 'f0'}
    assert gate.offer('leader', 0, 'l0', state_stamp=MS) is None        # stale
    assert gate.offer('leader', MS, 'l1', state_stamp=MS) is False
    assert gate.overdue(now=2.5) == []
    assert gate.overdue(now=3.5) == ['follower']
    assert gate.take(now=3.5) == {'leader': 'l1', 'follower': None}
