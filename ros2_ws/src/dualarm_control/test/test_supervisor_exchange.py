"""The supervisor node's core (supervisor_exchange.py): steps by stamp, resends, its status."""

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from dualarm_control.supervisor import (
    Supervisor,
    SupervisorInputs,
    SupervisorSettings,
    TrackingInput,
)
from dualarm_control.supervisor_exchange import STEP_INPUTS, SupervisorExchange

PERIOD_NS = 1_000_000


@pytest.fixture
def cell(held_cell):
    """Both arms' models and the inputs of a cell held at rest (the default plant)."""
    plant, leader, follower = held_cell
    hold = plant.holding_torques()
    state = plant.step(hold['leader'], hold['follower'])
    l_arm, f_arm = state.arms['leader'], state.arms['follower']
    at_limit = np.zeros(leader.nv, bool)
    at_limit[1] = True                       # the leader's shoulder at its limit
    inputs = {'leader_state': (l_arm.q, l_arm.qd), 'leader_reference': (l_arm.q, l_arm.qd),
              'tracking': TrackingInput(np.array([0.0, 0.0, 1e-3]), 1.2 * leader.torque_limits,
                                        leader.torque_limits, at_limit),
              'follower_state': (f_arm.q, f_arm.qd), 'follower_wrench': f_arm.wrench,
              'leader_wrench': l_arm.wrench}
    return leader, follower, inputs


def offer_all(exchange, stamp, inputs, names=STEP_INPUTS):
    """Offer ``names`` of a step in turn; return what each offer returned."""
    return [exchange.offer(stamp, name, inputs[name]) for name in names]


def test_a_step_is_computed_once_all_its_inputs_are_in_and_equals_the_laws(cell):
    leader, follower, inputs = cell
    settings = SupervisorSettings()
    exchange = SupervisorExchange(leader, follower, settings, realtime=False)
    answers = offer_all(exchange, 0, inputs, reversed(STEP_INPUTS))
    assert all(answer == ([], None) for answer in answers[:-1])
    resend, step_inputs = answers[-1]
    assert resend == [] and set(step_inputs) == set(STEP_INPUTS)
    output = exchange.step(0, step_inputs)
    (q1, qd1), (q2, qd2) = inputs['leader_state'], inputs['follower_state']
    expected = Supervisor(leader, follower, settings).step(SupervisorInputs(
        0, q1, qd1, q1, qd1, inputs['tracking'], q2, qd2, inputs['follower_wrench'],
        inputs['leader_wrench']))
    assert_array_equal(output.follower_wrench, expected.follower_wrench)
    assert_array_equal(output.leader_wrench, expected.leader_wrench)
    assert output.compensation.active              # the leader is past its limit
    status = exchange.status(output, inputs['tracking'])
    assert status['strategy'] == 'force_compensation' and status['compensation_active']
    assert status['position_error'] == pytest.approx(1e-3)
    assert status['joint_at_torque_limit'] == [False, True] + [False] * 4
    assert len(status['torque_correction']) == leader.nv and not status['load_known']
    assert status['joint_names'] == leader.joint_names


def test_a_state_sent_again_is_not_stepped_again_but_the_last_two_steps_are_resent(cell):
    leader, follower, inputs = cell
    exchange = SupervisorExchange(leader, follower, SupervisorSettings(), realtime=False)
    for k in range(3):
        step_inputs = offer_all(exchange, k * PERIOD_NS, inputs)[-1][1]
        exchange.step(k * PERIOD_NS, step_inputs)
        exchange.sent.append(f'messages of step {k}')
    # state 3 arrives, then the plant sends it again before step 3 could be computed
    assert exchange.offer(3 * PERIOD_NS, 'leader_state', inputs['leader_state']) == ([], None)
    resend, step_inputs = exchange.offer(3 * PERIOD_NS, 'leader_state', inputs['leader_state'])
    assert resend == ['messages of step 1', 'messages of step 2'] and step_inputs is None
    # an input of a stamp already stepped is ignored
    assert offer_all(exchange, 2 * PERIOD_NS, inputs, STEP_INPUTS[1:])[-1] == ([], None)


def test_realtime_steps_only_the_newest_stamp_it_heard_of(cell):
    leader, follower, inputs = cell
    exchange = SupervisorExchange(leader, follower, SupervisorSettings(), realtime=True)
    offer_all(exchange, 0, inputs, STEP_INPUTS[:-1])
    exchange.offer(PERIOD_NS, 'tracking', inputs['tracking'])   # the leader answered k = 1
    assert exchange.offer(0, STEP_INPUTS[-1], inputs[STEP_INPUTS[-1]]) == ([], None)
    assert exchange.diagnostics()['steps skipped (a newer one came)'] == 1


def test_a_restart_keeps_the_strategy_and_forgets_the_run(cell):
    leader, follower, inputs = cell
    exchange = SupervisorExchange(leader, follower, SupervisorSettings(), realtime=False)
    exchange.supervisor.set_strategy('none')
    exchange.step(0, offer_all(exchange, 0, inputs)[-1][1])
    exchange.sent.append('messages of step 0')
    before = exchange.supervisor
    exchange.restart()
    assert exchange.supervisor is not before and exchange.supervisor.strategy == 'none'
    assert len(exchange.sent) == 0
    resend, step_inputs = offer_all(exchange, 0, inputs)[-1]   # time started again at 0
    assert resend == [] and step_inputs is not None
    output = exchange.step(0, step_inputs)
    status = exchange.status(output, inputs['tracking'])
    assert status['strategy'] == 'none' and not status['compensation_active']
    assert status['torque_correction'] == [0.0] * leader.nv
    assert exchange.diagnostics() == {'strategy': 'none', 'load_known': False,
                                      'load_mass_kg': 0.0,
                                      'steps skipped (a newer one came)': 0}
