"""A node the starter did not start cannot join a run unnoticed (real processes, real DDS).

The wheels' Fast DDS has no DDS-Security, so anything on the domain may publish the cell's
topics or call /sim/start. Each loop topic has one publisher in a cell: the starter refuses
to start the plant beside a second one and fails a run that one joins, the nodes refuse a
topic with two publishers (the plant stopping the arms), and the plant refuses a second
/sim/start. Each case names who is there. The cells run in a namespace of their own on
the test's private domain (the starter then locks the namespace only, and the strays join
it there).
"""

import json
from pathlib import Path
import subprocess
import sys
import time

from ros_graph import (
    Listener,
    executable,
    graph_environment,
    private_domain,
    share,
    start_node,
    stop,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
PLANT_DEFAULTS = share('dualarm_sim', 'config', 'plant_simulator.yaml')
NAMESPACE = '/strangers'
IN_NAMESPACE = ['--ros-args', '-r', f'__ns:={NAMESPACE}']

# a stray: publishes zero efforts on /leader/effort_command at 100 Hz, printing once it is
# matched to a reader (the cell's plant)
EFFORT_PUBLISHER = """
import sys, time
import rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('stray_effort')
pub = node.create_publisher(JointState, 'leader/effort_command', 10)
said = False
while rclpy.ok():
    msg = JointState(name=[f'leader_joint_{i}' for i in range(1, 7)], effort=[0.0] * 6)
    pub.publish(msg)
    if not said and pub.get_subscription_count() > 0:
        print('matched', flush=True)
        said = True
    rclpy.spin_once(node, timeout_sec=0.01)
"""

# a stray: calls /sim/start as soon as the service appears, prints the answer
START_CALLER = """
import rclpy
from std_srvs.srv import Trigger
rclpy.init()
node = rclpy.create_node('stray_starter')
client = node.create_client(Trigger, 'sim/start')
while not client.wait_for_service(timeout_sec=0.05):
    pass
future = client.call_async(Trigger.Request())
rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
print('answer', future.result().success, future.result().message, flush=True)
"""


def _run_cell(report: Path, domain_id: int, env: dict, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(SCRIPT), '--domain-id', str(domain_id),
                             '--namespace', NAMESPACE, '--report', str(report),
                             '--no-record', *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _python(code: str, env: dict, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-c', code, *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_a_stray_plant_on_the_domain_is_refused_before_the_start(tmp_path):
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        stray = subprocess.Popen(
            [str(executable('dualarm_sim', 'plant_simulator')), '--ros-args', '--params-file',
             str(PLANT_DEFAULTS), '-p', 'autostart:=false', '-p', 'load_mass:=3.0', '-r',
             f'__ns:={NAMESPACE}'], env=env, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        try:
            cell = _run_cell(tmp_path / 'run', domain_id, env, '--duration', '0.5')
            output, _ = cell.communicate(timeout=300)
        finally:
            _, stray_output = stop(stray)
    assert cell.returncode == 1, output
    assert (f'nodes the starter did not start are on ROS_DOMAIN_ID {domain_id} in '
            f'{NAMESPACE}') in output, output
    assert f'2 nodes named {NAMESPACE}/plant_simulator' in output, output
    assert (f'publishers of {NAMESPACE}/leader/joint_states, where the cell has one: '
            f'{NAMESPACE}/plant_simulator, {NAMESPACE}/plant_simulator') in output, output
    # refused before /sim/start: neither plant stepped
    assert 'started by' not in stray_output, stray_output
    assert 'started by' not in (tmp_path / 'run' / 'plant_simulator.log').read_text()


def test_a_stray_effort_publisher_that_joins_fails_the_run_naming_it(tmp_path):
    report = tmp_path / 'run'
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        cell = _run_cell(report, domain_id, env, '--scenario', 'heavy_gravity',
                         '--duration', '60')
        stray = None
        try:
            deadline = time.monotonic() + 120
            log = report / 'plant_simulator.log'
            while not (log.is_file() and 'started by' in log.read_text()):
                assert cell.poll() is None and time.monotonic() < deadline, \
                    cell.communicate()[0] if cell.poll() is not None else 'no start'
                time.sleep(0.05)
            stray = _python(EFFORT_PUBLISHER, env, *IN_NAMESPACE)
            output, _ = cell.communicate(timeout=120)
        finally:
            if cell.poll() is None:
                cell.kill()
            if stray is not None:
                stop(stray)
    assert cell.returncode == 1, output
    result = json.loads((report / 'report.json').read_text())
    assert result['verdict']['verdict'] == 'failed'
    assert 'a node the starter did not start joined the run' in result['failure']
    assert f'{NAMESPACE}/stray_effort' in result['failure'], result['failure']
    assert (f'publishers of {NAMESPACE}/leader/effort_command, where the cell has one: '
            f'{NAMESPACE}/leader_position_controller, {NAMESPACE}/stray_effort'
            in result['failure']), result['failure']


def test_a_plant_given_two_commanders_stops_the_arms_and_says_who():
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        plant = start_node('dualarm_sim', 'plant_simulator', env, [PLANT_DEFAULTS],
                           ['clock_mode:=realtime', 'autostart:=true'])
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import String
        listener = Listener(env, {'/diagnostics': DiagnosticArray, '/sim/status': String},
                            latched=('/sim/status',))
        strays = []
        reason = 'publishers of /leader/effort_command, where the cell has one: '
        try:
            # one stray commands the arms: a stranger alone is one publisher too many
            strays.append(_python(EFFORT_PUBLISHER.replace("'stray_effort'", "'stray_0'"), env))

            def stopped() -> bool:
                return any(json.loads(m.data).get('protective_stop')
                           for m in listener.messages['/sim/status'])

            listener.wait(stopped, 60.0, 'the protective stop')
            stop_ = next(json.loads(m.data)['protective_stop']
                         for m in listener.messages['/sim/status']
                         if json.loads(m.data).get('protective_stop'))
            # a second joins after the stop: /diagnostics names who contests the input now
            strays.append(_python(EFFORT_PUBLISHER.replace("'stray_effort'", "'stray_1'"), env))

            def said() -> bool:
                return any(s.name == 'plant_simulator' and s.level == s.ERROR
                           and s.message == (f'protective stop: {reason}/stray_0; '
                                             f'{reason}/stray_0, /stray_1')
                           for m in listener.messages['/diagnostics'] for s in m.status)

            listener.wait(said, 30.0, "the plant's ERROR on /diagnostics naming both")
        finally:
            listener.close()
            for process in strays:
                stop(process)
            _, output = stop(plant)
    assert stop_['reason'] == f'{reason}/stray_0', stop_
    assert 'protective stop' in output


def test_a_run_whose_plant_a_stray_started_fails_naming_it(tmp_path):
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        caller = _python(START_CALLER, env, *IN_NAMESPACE)
        try:
            cell = _run_cell(tmp_path / 'run', domain_id, env, '--duration', '0.5')
            output, _ = cell.communicate(timeout=300)
            answer, _ = caller.communicate(timeout=60)
        finally:
            for process in (caller,):
                if process.poll() is None:
                    process.kill()
    # the stray called first (the starter calls once every data path is up): it started
    # the plant, which the starter sees before its own call, or its call is refused
    assert 'answer True started' in answer, answer
    assert cell.returncode == 1, output
    assert (f'the plant was started before the starter called {NAMESPACE}/sim/start: by '
            f'another caller on ROS_DOMAIN_ID {domain_id}' in output
            or '/sim/start refused: already running: started by an earlier call (autostart, '
               'or another caller on this domain)' in output), output


def test_a_second_sim_start_is_refused_by_the_plant():
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        plant = start_node('dualarm_sim', 'plant_simulator', env, [PLANT_DEFAULTS],
                           ['autostart:=false'])
        try:
            answers = [_python(START_CALLER, env).communicate(timeout=60)[0]
                       for _ in range(2)]
        finally:
            _, output = stop(plant)
    assert 'answer True started' in answers[0], answers
    assert 'answer False already running: started by an earlier call' in answers[1], answers
    assert 'called again while running: refused' in output
