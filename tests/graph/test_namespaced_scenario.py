"""A scenario file reaches its nodes in whatever namespace they run, as the README starts them.

The scenario files key their sections ``/**/NODE`` (config.section_node): rcl matches a
section to a node's fully qualified name, so a bare ``NODE:`` would reach /NODE only and a
node started by hand with ``-r __ns:=/cell9`` would run on its defaults without a word.
"""

import subprocess

from rcl_interfaces.srv import GetParameters
from ros_graph import Listener, executable, graph_environment, private_domain, share, stop

from dualarm_sim.scenario_check import node_section

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
NAMESPACE = '/cell9'


def _start_by_hand(package: str, node: str, env: dict, *params_files) -> subprocess.Popen:
    """As the README: the executable, --params-file for each file, then the namespace."""
    args = [str(executable(package, node)), '--ros-args']
    for path in params_files:
        args += ['--params-file', str(path)]
    args += ['-r', f'__ns:={NAMESPACE}']
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def test_nodes_started_by_hand_in_a_namespace_take_their_scenario():
    scenario = {node: node_section(SCENARIO, node)
                for node in ('plant_simulator', 'leader_position_controller')}
    # what the scenario sets differs from the defaults, or the test could not fail
    assert scenario['leader_position_controller']['gravity'] == [0.0, 0.0, 0.0]
    assert scenario['leader_position_controller']['trajectory'] == 'paper_printed'
    assert node_section(PLANT_DEFAULTS, 'plant_simulator')['gravity'][2] == -9.81
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        processes = [
            _start_by_hand('dualarm_control', 'leader_position_controller', env, SCENARIO),
            _start_by_hand('dualarm_sim', 'plant_simulator', env, PLANT_DEFAULTS, SCENARIO)]
        listener = Listener(env, {})
        try:
            def get(node: str, *names: str):
                client = listener.node.create_client(
                    GetParameters, f'{NAMESPACE}/{node}/get_parameters')
                listener.wait(client.service_is_ready, 60.0, f'{NAMESPACE}/{node}')
                future = client.call_async(GetParameters.Request(names=list(names)))
                listener.wait(future.done, 30.0, f'the parameters of {node}')
                return future.result().values

            gravity, trajectory, bound = get('leader_position_controller', 'gravity',
                                             'trajectory', 'position_error_bound')
            assert list(gravity.double_array_value) == [0.0, 0.0, 0.0]
            assert trajectory.string_value == 'paper_printed'
            assert bound.double_value == 1.016e-4
            gravity, mass, limits = get('plant_simulator', 'gravity', 'load_mass',
                                        'leader_torque_limits')
            assert list(gravity.double_array_value) == [0.0, 0.0, 0.0]
            assert mass.double_value == scenario['plant_simulator']['load_mass']
            assert list(limits.double_array_value)[5] == 3.0
        finally:
            listener.close()
            for process in processes:
                stop(process)
