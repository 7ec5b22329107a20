"""The plant simulator's stepping (dualarm_sim/plant_stepping.py): the commands a step applies."""

import json

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dualarm_control.config import ConfigError
from dualarm_sim.plant_stepping import RESEND_PERIOD, PlantStepping
from dualarm_sim.simulator_parameters import simulator_settings

PERIOD_NS = 1_000_000      # the default control period, 1 ms


class Clock:
    """A wall clock that moves only when told to [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def stepping(clock: Clock, **values) -> PlantStepping:
    return PlantStepping(simulator_settings(values), clock)


def holding(stepping: PlantStepping) -> dict[str, np.ndarray]:
    """Return efforts that hold both arms where they are (a quiet step)."""
    return {role: torque.copy() for role, torque in stepping.plant.holding_torques().items()}


def answer(stepping: PlantStepping, efforts, stamp: int | None = None):
    """Offer both arms' commands for the present state; return what the second returned."""
    stamp = stepping.state_stamp() if stamp is None else stamp
    assert stepping.offer('leader', stamp, efforts['leader']) is None
    return stepping.offer('follower', stamp, efforts['follower'])


def take(stepping: PlantStepping, commands) -> dict[str, bool]:
    """Step as the node does: the protective stop first, then the plant."""
    _, commands = stepping.protect(commands)
    return stepping.advance(commands)


def test_lockstep_steps_once_both_commands_for_the_state_are_in():
    clock = Clock()
    plant = stepping(clock)
    efforts = holding(plant)
    commands = answer(plant, efforts)
    assert set(commands) == {'leader', 'follower'}
    assert_allclose(commands['follower'], efforts['follower'], rtol=0, atol=0)
    assert take(plant, commands) == {}
    assert plant.step == 1 and plant.state_stamp() == PERIOD_NS
    # an answer to state 0 now is stale: counted, not applied
    assert plant.offer('leader', 0, efforts['leader']) is None
    assert plant.counters['leader_stale'] == 1
    assert plant.refusal(2 * PERIOD_NS) == ('stamp 0.002000 s is ahead of the plant '
                                            '(0.001000 s)')
    assert plant.refusal(PERIOD_NS) is None


def test_before_the_start_commands_are_dropped_and_state_0_is_resent():
    clock = Clock()
    plant = stepping(clock, autostart=False)
    efforts = holding(plant)
    assert not plant.running
    assert answer(plant, efforts) is None
    poll = plant.poll()
    assert poll.resend and not poll.missing and poll.commands is None
    clock.now += 5.0
    assert plant.start() and plant.running and not plant.start()
    assert plant.status()['wall_time_s'] == 0.0
    assert answer(plant, efforts) is not None       # state 0 answered after the start


def test_a_silent_arm_holds_after_the_lockstep_timeout():
    clock = Clock()
    plant = stepping(clock, lockstep_timeout=1.0)
    efforts = holding(plant)
    poll = plant.poll()                   # not started: step 0 waits for both arms
    assert not poll.missing and not poll.resend
    assert poll.waiting.startswith('effort commands from leader, follower (lockstep: step 0')
    take(plant, answer(plant, efforts))
    assert plant.offer('leader', plant.state_stamp(), efforts['leader']) is None
    clock.now += RESEND_PERIOD + 0.01     # unanswered: resend, not yet overdue
    poll = plant.poll()
    assert poll.resend and not poll.missing and poll.waiting is None
    clock.now += 1.0
    poll = plant.poll()
    assert poll.missing == ['follower'] and poll.waited == pytest.approx(1.26)
    assert poll.commands['follower'] is None and poll.commands['leader'] is not None
    assert plant.counters['follower_missed'] == 1
    assert take(plant, poll.commands) == {'follower': True}      # its drives hold
    assert take(plant, answer(plant, efforts)) == {'follower': False}


def test_realtime_counts_late_and_missing_commands():
    clock = Clock()
    plant = stepping(clock, clock_mode='realtime', command_timeout=0.1)
    efforts = holding(plant)
    commands = plant.realtime_commands()             # nothing came yet
    assert commands == {'leader': None, 'follower': None}
    assert plant.counters['leader_missed'] == plant.counters['follower_missed'] == 1
    assert answer(plant, efforts) is None            # realtime: the timer steps
    commands = plant.realtime_commands()
    assert all(command is not None for command in commands.values())
    take(plant, commands)
    clock.now += 0.001
    commands = plant.realtime_commands()             # the newest answers state 0: late
    assert plant.counters['leader_late'] == plant.counters['follower_late'] == 1
    take(plant, commands)
    clock.now += 0.2                                 # older than command_timeout
    assert plant.realtime_commands() == {'leader': None, 'follower': None}
    assert plant.counters['leader_missed'] == 2


def test_the_run_ends_at_its_duration_with_the_step_periods_measured():
    clock = Clock()
    plant = stepping(clock, duration=0.004)
    efforts = holding(plant)
    for k in range(4):
        assert plant.end() is None
        clock.now += 0.002 if k % 2 else 0.001     # wall periods 1 and 2 ms
        take(plant, answer(plant, efforts))
    assert plant.end() == 'reached duration 0.004 s: stopped stepping' and plant.finished
    status = json.loads(json.dumps(plant.status()))
    assert status['step'] == 4 and status['finished'] and status['protective_stop'] is None
    period = status['step_period_s']                 # from step 2 on (the first follows start)
    assert period['count'] == 3
    assert_allclose([period['min'], period['max'], period['mean']], [1e-3, 2e-3, 5e-3 / 3],
                    rtol=1e-9)
    assert status['timing'] is None and status['counters']['leader_at_limit'] == 0


def test_a_protective_stop_holds_both_arms_and_ends_the_run():
    clock = Clock()
    plant = stepping(clock, safety_position_error=0.01, safety_stop_time=0.002)
    efforts = holding(plant)
    q = plant.plant.state.arms['leader'].q
    plant.references.add(plant.state_stamp(), q + 0.2, np.zeros_like(q))   # far off
    tripped, commands = plant.protect(answer(plant, efforts))
    assert tripped is not None and tripped.step == 0
    assert "the leader's following error" in tripped.reason
    assert commands == {'leader': None, 'follower': None}
    assert plant.advance(commands) == {'leader': True, 'follower': True}
    assert plant.end() is None
    take(plant, answer(plant, efforts))
    assert plant.end().startswith("protective stop (the leader's following error")
    assert plant.status()['protective_stop']['step'] == 0
    assert plant.diagnostics()['protective_stop'].endswith('at 0.000 s')


def test_a_wrong_initial_q_names_its_parameter():
    with pytest.raises(ConfigError, match="'leader_initial_q' needs 6 values, got 2"):
        stepping(Clock(), leader_initial_q=[0.0, 0.0])
