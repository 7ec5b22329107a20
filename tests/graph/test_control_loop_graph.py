"""The real simulator and the two real controller nodes close the loop over DDS.

The paper's Section 4 set-up (scenarios/paper_section4.yaml) along Eqs. 47-50, 3.9 s in
lockstep: a 2 kg load is carried within delta with no joint at its limit, the paper's 8 kg
load drives the leader's joint 6 into its 3 N m limit and its error past delta.
"""

import subprocess

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from ros_graph import (
    executable,
    graph_environment,
    private_domain,
    run_lockstep_graph,
    share,
)

from dualarm_msgs.msg import LeaderTracking

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
LIGHT = share('dualarm_control', 'scenarios', 'light_load.yaml')
STEPS = 3900                                            # duration 3.9 s at 1 ms


@pytest.fixture
def env():
    with private_domain() as domain_id:
        yield graph_environment(domain_id)


def run_paper_scenario(env, extra_files=()):
    messages = run_lockstep_graph(
        env, [('dualarm_control', 'leader_position_controller', [SCENARIO], []),
              ('dualarm_control', 'follower_force_controller', [SCENARIO], []),
              ('dualarm_sim', 'plant_simulator', [PLANT_DEFAULTS, SCENARIO, *extra_files],
               ['autostart:=false'])],
        {'/leader/tracking': LeaderTracking, '/follower/wrench': WrenchStamped}, STEPS)
    return messages['/leader/tracking'], messages['/follower/wrench']


def wrench_array(messages):
    return np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                      m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]
                     for m in messages])


def test_a_2kg_load_is_carried_within_delta(env):
    tracking, wrenches = run_paper_scenario(env, [LIGHT])          # scenarios/light_load
    eps = np.array([m.position_error_norm for m in tracking])
    delta = tracking[0].position_error_bound
    assert delta == pytest.approx(1.016e-4)
    assert eps.max() < delta                     # measured here: 5.2e-5 m
    assert not any(any(m.joint_at_torque_limit) for m in tracking)
    # the follower's desired wrench is zero: its sensor must read (nearly) nothing
    measured = wrench_array(wrenches[10:])
    assert np.abs(measured[:, :3]).max() < 0.1  # [N]; measured here: 0.01 N
    assert np.abs(measured[:, 3:]).max() < 0.02  # [N m]


def test_the_paper_8kg_load_saturates_joint_6(env):
    tracking, _ = run_paper_scenario(env)
    eps = np.array([m.position_error_norm for m in tracking])
    at_limit = np.array([m.joint_at_torque_limit for m in tracking])
    required = np.array([m.torque_required for m in tracking])
    assert at_limit[:, 5].any()                  # joint 6 asks for more than 3 N m
    assert np.abs(required[:, 5]).max() > 3.0
    assert not at_limit[:, :5].any()             # the other joints have margin
    assert eps.max() > tracking[0].position_error_bound


@pytest.mark.parametrize('node, parameter, named', [
    ('leader_position_controller', 'omega:=-1.0', 'omega'),
    ('leader_position_controller', 'trajectory:=circle', 'trajectory'),
    ('leader_position_controller', 'q_i:=[0.0]', 'q_i'),
    ('leader_position_controller', 'leader_torque_limits:=[1.0, 2.0]', 'leader_torque_limits'),
    ('follower_force_controller', 'force_kp:=1.5', 'force_kp'),
    ('follower_force_controller', 'follower_arm:=puma600', 'follower_arm'),
])
def test_controllers_refuse_bad_parameters(env, node, parameter, named):
    result = subprocess.run([str(executable('dualarm_control', node)), '--ros-args', '-p',
                             parameter], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert named in result.stdout + result.stderr
