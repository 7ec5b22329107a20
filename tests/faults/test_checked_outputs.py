"""run_cell.py checks its outputs and the values no single spec sees, before any node starts.

The report and bag folders (issue 31, 4): an explicit --bag that exists and holds anything
is refused unless --overwrite (rosbag2 writes a new bag only); the default bag, DIR/run in
the report folder the starter owns, is replaced run after run; a file in the way or a
folder nobody may create is one line naming it. The values that are wrong only together
(the control period against the plant's dt, the follower's integral step) and a
ROS_DOMAIN_ID with no DDS ports are refused the same way, before a node could die of them.
A refused run exits 1, as every refusal of run_cell.py does (a bad scenario, a namespace).
"""

from pathlib import Path
import subprocess
import sys

import pytest

from dualarm_control.config import ConfigError, resolve
from dualarm_control.force_control import FOLLOWER_PARAMETERS
from dualarm_sim.simulator_parameters import SIMULATOR_PARAMETERS

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / 'scripts' / 'run_cell.py'
REFUSED = 1          # run_cell.py's status for a run refused before it starts
# a folder nobody may create, root included: sysfs takes no new entries
NOT_CREATABLE = Path('/sys/dualarm_checked_outputs')


def run_cell(*args, timeout=120):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def refused_in_one_line(result, folder: Path) -> str:
    """Return the one line of a run refused before any node started (nothing logged)."""
    assert result.returncode == REFUSED, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('run_cell: '), result.stderr
    assert result.stdout == '' and not list(folder.rglob('*.log')), result.stdout
    return lines[0]


def test_an_existing_bag_folder_is_refused_unless_overwrite(tmp_path):
    bag, report = tmp_path / 'bag', tmp_path / 'report'
    bag.mkdir()
    (bag / 'old_0.mcap').write_bytes(b'an earlier run')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    line = refused_in_one_line(run_cell('--bag', bag, '--report', report, '--duration', '0.05'),
                               tmp_path)
    assert line == (f'run_cell: --bag {bag}: the folder exists and is not empty (an earlier '
                    'bag?): give another path, or --overwrite to replace it')
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'old_0.mcap']
    assert not report.exists()

    result = run_cell('--bag', bag, '--overwrite', '--report', report, '--duration', '0.05',
                      '--composed')
    assert result.returncode == 0, result.stdout + result.stderr
    assert (bag / 'bag_0.mcap').is_file() and not (bag / 'old_0.mcap').exists()


def test_the_default_bag_is_replaced_run_after_run(tmp_path):
    # the bag of an earlier run into the same report folder (an older layout's file name)
    stale = tmp_path / 'run' / 'stale_0.mcap'
    stale.parent.mkdir()
    stale.write_bytes(b'an earlier run')
    result = run_cell('--report', tmp_path, '--duration', '0.05', '--composed')
    assert result.returncode == 0, result.stdout + result.stderr
    assert sorted(p.suffix for p in (tmp_path / 'run').iterdir()
                  if p.suffix == '.mcap') == ['.mcap']
    assert (tmp_path / 'run' / 'run_0.mcap').is_file() and not stale.exists()


@pytest.mark.parametrize(('option', 'where', 'reason'), [
    ('--bag', 'file', 'a file, not a bag folder'),
    ('--bag', 'file/bag', '{tmp}/file is a file, not a folder'),
    ('--bag', NOT_CREATABLE, 'cannot create the folder: '),
    ('--report', 'file', 'is a file, not a folder'),
    ('--report', 'file/report', '{tmp}/file is a file, not a folder'),
    ('--report', NOT_CREATABLE, 'cannot create the folder: '),
])
def test_an_output_the_run_cannot_write_is_one_line_naming_it(tmp_path, option, where,
                                                              reason):
    (tmp_path / 'file').write_text('in the way\n')
    path = tmp_path / where
    if where == NOT_CREATABLE and not NOT_CREATABLE.parent.is_dir():
        pytest.skip('no sysfs here')
    report = [] if option == '--report' else ['--report', tmp_path / 'report']
    line = refused_in_one_line(run_cell(option, path, *report, '--duration', '0.05'),
                               tmp_path)
    assert line.startswith(f'run_cell: {option} {path}: '), line
    if where == NOT_CREATABLE:       # as root: creating it fails; else: not writable
        assert reason in line or 'not writable (/sys): permission denied' in line, line
    else:
        assert line.endswith(reason.format(tmp=tmp_path)), line
    assert (tmp_path / 'file').read_text() == 'in the way\n'


@pytest.mark.parametrize(('args', 'expected'), [
    (('--rate', '300'), '--rate 300 Hz: plant_simulator: dt: 0.001: control_period 0.00333333 '
                        's must be a whole number of the physics step dt 0.001 s'),
    (('--rate', '2000'), '--rate 2000 Hz: plant_simulator: dt: 0.001: control_period 0.0005 s '
                         'must be a whole number of the physics step dt 0.001 s'),
    (('-p', 'follower_force_controller.force_ki:=1000.0'),
     'follower_force_controller: force_ki: 1000.0: force_ki * control_period must stay below '
     '1 (the integral of the wrench error), got 1000 1/s * 0.001 s = 1'),
    (('--rate', '500', '-p', 'follower_force_controller.force_ki:=600.0'),
     '--rate 500 Hz: follower_force_controller: force_ki: 600.0: force_ki * control_period'),
    (('--domain-id', '300'), '--domain-id 300: ROS_DOMAIN_ID must be 0-232'),
    (('-p', 'leader_position_controller.q_f:=[0.1, 0.2, 0.3, 0.4, 0.5]'),
     'q_i, q_f and qdd need the same length, got (6,), (5,), (6,)'),
])
def test_values_wrong_together_are_refused_before_any_node_starts(tmp_path, args, expected):
    report = tmp_path / 'report'
    line = refused_in_one_line(run_cell(*args, '--report', report, '--duration', '0.05'),
                               tmp_path)
    assert expected in line, line
    assert not report.exists()                      # nothing was started or written


def test_a_leader_path_outside_the_joint_limits_is_refused_unless_the_stop_is_off(tmp_path):
    """The estimation scenario with its old amplitudes: leader joint 5 passes 100 deg."""
    report = tmp_path / 'report'
    wide = ('--scenario', 'estimation', '--duration', '2', '--report', report,
            '-p', 'leader_position_controller.excitation_amplitudes:=[0.1, 0.1, 0.15, 0.3, '
                  '0.3, 0.3]')
    line = refused_in_one_line(run_cell(*wide), tmp_path)
    assert ("the leader's reference takes joint 5 to 100.03 deg at 1.250 s, outside its "
            'limits [-100.0, 100.0] deg') in line, line
    assert not report.exists()
    # with the plant's joint-limit stop off the starter lets it run (the arms pass)
    ran = run_cell(*wide, '-p', 'plant_simulator.safety_joint_limits:=false', '--duration',
                   '0.05', timeout=300)
    assert ran.returncode in (0, 3), ran.stdout + ran.stderr


def test_a_hand_started_node_checks_the_same_relation():
    # the plant's settings and any resolve() of a node's specs refuse what the starter does
    with pytest.raises(ConfigError, match='must be a whole number of the physics step'):
        resolve(SIMULATOR_PARAMETERS, {'control_period': 1 / 300})
    with pytest.raises(ConfigError, match=r"'force_ki' = 600.0: force_ki \* control_period"):
        resolve(FOLLOWER_PARAMETERS, {'force_ki': 600.0, 'control_period': 0.002})
    assert resolve(FOLLOWER_PARAMETERS, {'force_ki': 600.0})['force_ki'] == 600.0
    assert resolve(SIMULATOR_PARAMETERS, {'control_period': 0.004, 'dt': 0.0005})
