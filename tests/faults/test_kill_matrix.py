"""Losing a node: each of the five is SIGKILLed in turn mid-run and started again.

The heavy-load case (scenarios/heavy_gravity.yaml: an 8 kg bar, gravity, Strategy 2),
five processes in lockstep over DDS. For each node in turn: SIGKILL, a few seconds
without it, the same executable started again with the same parameters; then the graph
must have resumed its task (the steps go on at the normal rate, the restarted node
answers). Over the whole run: no applied torque beyond a joint's limit, no NaN in any
message, the grasp wrenches bounded (the bar neither dropped nor crushed).

What the others do meanwhile (docs/faults.md's table): a dead controller's drives hold after
``lockstep_timeout`` (the plant steps once per timeout, counting it missed); a dead
supervisor is waited for once (``compensation_timeout``, ``feedforward_timeout``), then
the arms run without it (zero compensation and feed-forward) until it is back; a dead
estimator is waited for by nobody; a dead plant stops the loop, and its restart starts
the task again from t = 0 (the nodes see time start again and drop the old run's state).
"""

import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from ros_graph import (
    Listener,
    graph_environment,
    lockstep_cell,
    private_domain,
    share,
    start_node,
    stop,
)
from sensor_msgs.msg import JointState

from dualarm_control.arm_description import load_arm
from dualarm_msgs.msg import CompensationStatus, LoadEstimate

SCENARIO = share('dualarm_control', 'scenarios', 'heavy_gravity.yaml')
NODES = lockstep_cell(SCENARIO, 'lockstep_timeout:=1.0')   # name -> (package, files, overrides)
# the fault detectors' own timeouts (the starter lengthens them against a loaded machine)
NODES['follower_force_controller'][2].append('compensation_timeout:=0.5')
NODES['leader_position_controller'][2].append('feedforward_timeout:=0.5')
TOPICS = {'/leader/joint_states': JointState, '/follower/joint_states': JointState,
          '/leader/wrench': WrenchStamped, '/follower/wrench': WrenchStamped,
          '/leader/effort_command': JointState, '/follower/effort_command': JointState,
          '/compensation/status': CompensationStatus, '/load_estimate': LoadEstimate,
          '/diagnostics': DiagnosticArray}
EVIDENCE = {   # name -> (a topic only it publishes, messages that show it is back)
    'plant_simulator': ('/leader/joint_states', 20),
    'leader_position_controller': ('/leader/effort_command', 20),
    'follower_force_controller': ('/follower/effort_command', 20),
    'compensation_supervisor': ('/compensation/status', 20),
    'load_estimator': ('/load_estimate', 2),
}
RESUMED = 150          # steps at the normal rate after a restart: the graph resumed
SUPERVISOR_INPUTS = {'leader_position_controller': '/leader/feedforward_wrench lost',
                     'follower_force_controller': '/follower/compensation_wrench lost'}


def arms_took_the_supervisor_again(diagnostics) -> bool:
    """Whether both arms' /diagnostics, among ``diagnostics``, said the input is not lost."""
    back = set()
    for msg in diagnostics:
        for status in msg.status:
            key = SUPERVISOR_INPUTS.get(status.name)
            if key is not None and any(v.key == key and v.value == 'False'
                                       for v in status.values):
                back.add(status.name)
    return back == set(SUPERVISOR_INPUTS)
DEAD = 3.0             # [s] wall time a node stays dead


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def start(name, env):
    package, files, overrides = NODES[name]
    return start_node(package, name, env, files, overrides)


def test_each_node_killed_and_restarted_mid_run(env):
    listener = Listener(env, TOPICS, depth=100_000, latched=('/load_estimate',))
    processes = {name: start(name, env) for name in NODES}
    states = listener.messages['/leader/joint_states']
    outputs, timeline = {}, []

    def steps() -> int:
        return len(states)

    def run_for(count: int, what: str, timeout: float = 120.0) -> None:
        target = steps() + count
        listener.wait(lambda: steps() >= target or any(
            p.poll() is not None for p in processes.values()), timeout, what)
        dead = {n: p.returncode for n, p in processes.items() if p.poll() is not None}
        assert not dead, (dead, {n: stop(processes[n])[1][-3000:] for n in dead})

    try:
        listener.wait_for_first_messages(60.0)
        listener.start_plant()
        run_for(300, 'the first 300 steps')
        for name in ('load_estimator', 'compensation_supervisor',
                     'follower_force_controller', 'leader_position_controller',
                     'plant_simulator'):
            before = steps()
            processes[name].send_signal(signal.SIGKILL)
            code, output = stop(processes[name])
            outputs[f'{name} (killed)'] = output
            assert code == -signal.SIGKILL
            _spin_for(listener, DEAD)
            during = steps() - before
            if name == 'plant_simulator':
                # what it published before it died may still be on its way to this listener
                # (55 states of a busy machine's backlog, seen once): once that is in, none
                settled = steps()
                _spin_for(listener, 1.0)
                assert steps() == settled, 'states heard from a killed plant'
            topic, count = EVIDENCE[name]
            heard = len(listener.messages[topic])
            processes[name] = start(name, env)
            if name == 'plant_simulator':
                listener.wait(lambda heard=heard: len(states) > heard, 60.0, 'the restarted plant')
                listener.start_plant()
            if name == 'compensation_supervisor':
                # the arms take its wrenches again, each once it has discovered the new
                # writer (which can take longer than the listener's discovery of it)
                since = len(listener.messages['/diagnostics'])
                listener.wait(lambda since=since: arms_took_the_supervisor_again(
                    listener.messages['/diagnostics'][since:]), 60.0,
                    "both arms taking the restarted supervisor's wrenches")
            listener.wait(lambda t=topic, n=heard + count: len(listener.messages[t]) >= n, 60.0,
                          f'{name} back on {topic}')
            run_for(RESUMED, f'{RESUMED} steps after {name} came back')
            timeline.append((name, during, steps() - before))
    finally:
        listener.close()
        # every process stopped before any exit code is judged: none is left behind to
        # talk on this domain to the next test
        codes = {}
        for name, process in processes.items():
            codes[name], outputs[name] = stop(process)
    for name, code in codes.items():
        assert code == 0, (name, outputs[name][-3000:])

    # what the others did while each one was dead (steps taken in DEAD seconds)
    during = {name: count for name, count, _ in timeline}
    assert during['load_estimator'] > 100             # nobody waits for it
    for name in ('follower_force_controller', 'leader_position_controller'):
        # its drives hold, the plant steps once a lockstep_timeout (1 s): a few steps where
        # the graph makes hundreds (9-10 measured, once 44 on a loaded machine)
        assert 1 <= during[name] < 0.2 * during['load_estimator'], during
    assert during['compensation_supervisor'] > 20     # waited for once, then not
    # both arms said they stopped waiting for the dead supervisor, then that it was back
    for name in ('follower_force_controller', 'leader_position_controller'):
        output = outputs[f'{name} (killed)']
        assert 'answering without it until it comes again' in output, output
        assert 'waiting for it again' in output, output
    # and every node saw time start again when the plant was restarted
    for name in ('leader_position_controller', 'follower_force_controller',
                 'compensation_supervisor', 'load_estimator'):
        assert 'time started again at' in outputs[name], outputs[name]

    # bounded everything, over the whole run
    arms = {role: load_arm('puma560', f'{role}_') for role in ('leader', 'follower')}
    for topic, messages in listener.messages.items():
        for msg in messages:
            for field in ('position', 'velocity', 'effort'):
                values = getattr(msg, field, None)
                if values is not None:
                    assert all(math.isfinite(v) for v in values), (topic, field)
            if isinstance(msg, WrenchStamped):
                force = msg.wrench.force
                torque = msg.wrench.torque
                values = [force.x, force.y, force.z, torque.x, torque.y, torque.z]
                assert all(math.isfinite(v) for v in values), topic
                assert math.hypot(force.x, force.y, force.z) < 8.0 * 9.81 * 5, topic
                assert math.hypot(torque.x, torque.y, torque.z) < 100.0, topic
    for role, arm in arms.items():
        applied = np.array([msg.effort for msg in listener.messages[f'/{role}/joint_states']])
        assert np.all(np.abs(applied) <= arm.torque_limits + 1e-9), role
    print({name: {'steps while dead': count, 'steps until resumed': total}
           for name, count, total in timeline})


def _spin_for(listener, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        listener.executor.spin_once(timeout_sec=0.05)
