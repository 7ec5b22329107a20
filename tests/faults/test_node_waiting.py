"""A node started alone says what it waits for, on /diagnostics, with or without sim time.

`ros2 run dualarm_sim plant_simulator` with nobody else: /diagnostics WARN naming what the
plant waits for (/sim/start, or the arms' effort commands), not "ok". A controller with
-p use_sim_time:=true, before any /clock: its /diagnostics still comes (wall-time timers).
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from ros_graph import Listener, graph_environment, private_domain, share, start_node, stop

from dualarm_sim.bringup.starter.install_paths import scenario_path

PLANT_PARAMS = share('dualarm_sim', 'config', 'plant_simulator.yaml')


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def statuses_of(env, start, name, done, timeout=20.0):
    """Start a node, keep its DiagnosticStatus messages until ``done(statuses)``."""
    listener = Listener(env, {'/diagnostics': DiagnosticArray})
    process = start()
    try:
        def mine():
            return [s for m in listener.messages['/diagnostics'] for s in m.status
                    if s.name == name]
        listener.wait(lambda: done(mine()), timeout, f'{name} on /diagnostics')
        return mine()
    finally:
        stop(process)
        listener.close()


@pytest.mark.parametrize(('overrides', 'expected'), [
    (['autostart:=false'], 'waiting for /sim/start (autostart is false)'),
    ([], 'waiting for effort commands from leader, follower (lockstep: step 0'),
])
def test_the_plant_alone_says_what_it_waits_for(env, overrides, expected):
    statuses = statuses_of(
        env, lambda: start_node('dualarm_sim', 'plant_simulator', env, [PLANT_PARAMS],
                                overrides),
        'plant_simulator', lambda found: any(expected in s.message for s in found))
    waiting = [s for s in statuses if expected in s.message]
    assert waiting and all(s.level == DiagnosticStatus.WARN for s in waiting)


def test_a_controller_on_sim_time_still_publishes_its_diagnostics(env):
    statuses = statuses_of(
        env, lambda: start_node('dualarm_control', 'leader_position_controller', env,
                                [scenario_path('paper_section4')], ['use_sim_time:=true']),
        'leader_position_controller', lambda found: len(found) >= 2)
    assert len(statuses) >= 2              # no /clock at all: the timer is on wall time
