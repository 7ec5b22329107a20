"""The MuJoCo plant (dualarm_sim/mujoco_plant.py) against pinocchio's and against physics.

The two plants share the URDFs and the configuration, not the code that steps them: the
mass matrices must agree to rounding, a cell at rest must weigh its load, the same
open-loop torques must move both alike within what MuJoCo's soft weld allows, and the
frames, signs, limits and the protective stop must be the ones docs/hardware.md states.
"""

from dataclasses import replace
import sys
import xml.etree.ElementTree as ElementTree

import mujoco
import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dualarm_control.arm_description import load_arm, load_urdf, puma560_urdf_path
from dualarm_control.config import ConfigError
from dualarm_sim.closed_loop import scenario_values
from dualarm_sim.mujoco_model import WELD_SOLIMP, build_cell_model
from dualarm_sim.mujoco_plant import MujocoPlant
from dualarm_sim.physics import make_plant
from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.plant_stepping import PlantStepping
from dualarm_sim.sensors import SensorSpec
from dualarm_sim.simulator_parameters import simulator_settings

ROLES = ('leader', 'follower')


def _ur5_config() -> tuple[PlantConfig, np.ndarray]:
    from dualarm_sim.bringup.starter.install_paths import scenario_path
    settings = simulator_settings(scenario_values(scenario_path('ur5_pair'))['plant_simulator'])
    return (replace(settings.plant, load_lift_time=0.0),
            np.asarray(settings.leader_initial_q))


def _held_on_both(config: PlantConfig, steps: int):
    """Step both plants ``steps`` times with pinocchio's holding torques.

    Return the MuJoCo plant and both plants' last states (pinocchio's first).
    """
    ours, theirs = DualArmPlant(config), MujocoPlant(config)
    ours.reset()
    theirs.reset()
    hold = ours.holding_torques()
    for _ in range(steps):
        a = ours.step(hold['leader'], hold['follower'])
        b = theirs.step(hold['leader'], hold['follower'])
    return theirs, a, b


def _mujoco_state(plant: MujocoPlant, q: np.ndarray, v: np.ndarray) -> None:
    """Put pinocchio's (q, v) of the chain into MuJoCo's data."""
    data, cell = plant.data, plant.cell
    data.qpos[cell.qpos] = q[:12]
    data.qpos[cell.load_qpos:cell.load_qpos + 3] = q[12:15]
    data.qpos[cell.load_qpos + 3:cell.load_qpos + 7] = q[[18, 15, 16, 17]]
    rotation = pin.Quaternion(q[18], q[15], q[16], q[17]).toRotationMatrix()
    data.qvel[cell.dofs] = v[:12]
    data.qvel[cell.load_dof:cell.load_dof + 3] = rotation @ v[12:15]
    data.qvel[cell.load_dof + 3:cell.load_dof + 6] = v[15:18]
    mujoco.mj_forward(plant.model, data)


@pytest.mark.parametrize('arm', ['puma560', 'ur5'])
def test_the_mass_matrix_and_the_bias_are_pinocchio_s_to_rounding(arm):
    """MuJoCo reads the URDF as pinocchio does, the PUMA's link 1 treatment changes nothing
    and the load's inertia sits in its own axes: M(q) and b(q, v) of the whole chain agree
    (the load's linear rows after the change from body to world axes)."""
    config, q0 = (PlantConfig(), None) if arm == 'puma560' else _ur5_config()
    ours, theirs = DualArmPlant(config), MujocoPlant(config)
    ours.reset(q0)
    theirs.reset(q0)
    assert theirs.cell.treated == (('leader_link1', 'follower_link1') if arm == 'puma560'
                                   else ())
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = ours.q.copy()
        q[:12] += 0.3 * rng.standard_normal(12)
        v = 0.5 * rng.standard_normal(18)
        mass = pin.crba(ours.model, ours.data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.rnea(ours.model, ours.data, q, v, np.zeros(18))
        _mujoco_state(theirs, q, v)
        full = np.zeros((18, 18))
        mujoco.mj_fullM(theirs.model, theirs.data, full)
        cell = theirs.cell
        order = np.concatenate([cell.dofs, np.arange(cell.load_dof, cell.load_dof + 6)])
        rotation = pin.Quaternion(q[18], q[15], q[16], q[17]).toRotationMatrix()
        change = np.eye(18)                        # MuJoCo's load velocity from pinocchio's
        change[12:15, 12:15] = rotation
        mapped = change.T @ full[np.ix_(order, order)] @ change
        assert_allclose(mapped, mass, atol=1e-10 * np.abs(mass).max())
        assert_allclose(theirs.data.qfrc_bias[cell.dofs], bias[:12],
                        atol=1e-10 * np.abs(bias).max())


def test_at_rest_the_wrist_forces_sum_to_m_g_on_both_physics():
    """Both plants held by MuJoCo's own static balance weigh the load: in world axes the two
    sensor forces sum to m g, and the moments about the centre of mass cancel."""
    config = PlantConfig()
    for plant in (DualArmPlant(config), MujocoPlant(config)):
        plant.reset()
        hold = plant.holding_torques()
        for _ in range(300):
            state = plant.step(hold['leader'], hold['follower'])
        centre = plant.load_placement().translation
        force, moment = np.zeros(3), np.zeros(3)
        for role in ROLES:
            arm = plant.arms[role]
            sensor = arm.placement(state.arms[role].q, arm.sensor_frame)
            f = sensor.rotation @ state.arms[role].true_wrench[:3]
            force += f
            moment += (sensor.rotation @ state.arms[role].true_wrench[3:]
                       + np.cross(sensor.translation - centre, f))
        weight = config.load.mass * np.asarray(config.gravity)
        assert_allclose(force, weight, atol=1e-6 * np.linalg.norm(weight))
        assert_allclose(moment, 0.0, atol=1e-6)
        assert np.abs(state.arms['leader'].qd).max() < 1e-5


def test_the_same_torques_move_both_plants_alike_for_half_a_second():
    """Open loop, 0.5 s of a 2 Hz torque on top of the holding torques.

    The models are the same (previous test), the integrator is the same semi-implicit Euler
    at the same dt: what parts them is MuJoCo's soft weld. Its impedance d = WELD_SOLIMP[0]
    lets it pass d of the constraint force the step needs, so the motions part by about
    (1 - d) of how far they go (2.6e-5 of 70 mrad measured), plus the weld's settling in its
    first few steps (3.8e-7 rad by step 10). The bound: 10 (1 - d) of the motion plus 1e-5
    rad, about 40x what is measured, and 1/400 of what a load inertia in the wrong axes gave.
    """
    config = PlantConfig()
    ours, theirs = DualArmPlant(config), MujocoPlant(config)
    ours.reset()
    theirs.reset()
    hold = ours.holding_torques()
    start = ours.q[:12].copy()
    for k in range(1, 501):
        push = np.array([2.0, 4.0, 2.0, 0.5, 0.5, 0.5]) * np.sin(2 * np.pi * 2.0 * k * 1e-3)
        a = ours.step(hold['leader'] + push, hold['follower'] - push)
        b = theirs.step(hold['leader'] + push, hold['follower'] - push)
    motion = np.abs(ours.q[:12] - start).max()
    assert motion > 0.05                                   # it really moves
    bound = 10 * (1 - WELD_SOLIMP[0]) * motion + 1e-5
    assert np.abs(ours.q[:12] - theirs.q[:12]).max() < bound
    assert np.abs(a.load_pose.translation - b.load_pose.translation).max() < bound
    for role in ROLES:
        assert_allclose(b.arms[role].true_wrench, a.arms[role].true_wrench, atol=1e-2)


def test_the_weld_drifts_less_than_10_micrometres_in_a_fast_motion():
    """MuJoCo's welds are soft (WELD_SOLREF, WELD_SOLIMP): along 2 s of a chain thrown into
    motion without gravity (the pinocchio plant's closure test), each grasp stays within
    10 um (the bound pinocchio's Baumgarte closure is held to) and 50 urad of its pose
    (measured: 2.5 um and 21 urad; pinocchio's plant 5.1 um)."""
    plant = MujocoPlant(PlantConfig(gravity=(0.0, 0.0, 0.0)))
    plant.reset(leader_qd=0.5 * np.random.default_rng(1).normal(size=6))
    zero = np.zeros(6)
    position = rotation = 0.0
    for k in range(2000):
        plant.step(zero, zero)
        if k % 20 == 0:
            position = max(position, plant.closure_errors().max())
            rotation = max(rotation, plant.closure_rotation_errors().max())
    assert np.abs(plant.state.arms['leader'].qd).max() > 0.05
    assert position < 1e-5 and rotation < 5e-5


def test_sensor_frames_and_signs_are_the_hardware_contract():
    """The same holding torques on both plants read the same wrenches, in each sensor's own
    frame, force and moment: the wrench the load exerts on the arm (the negative of what
    MuJoCo's sensors report); bias adds on and noise stays the scenario's."""
    bias = (1.0, -2.0, 3.0, 0.1, -0.2, 0.3)
    theirs, a, b = _held_on_both(PlantConfig(leader_sensor=SensorSpec(bias=bias)), 200)
    for role in ROLES:
        assert_allclose(b.arms[role].true_wrench, a.arms[role].true_wrench, atol=1e-4)
    assert_allclose(b.arms['leader'].true_wrench[:3], [0.0, 0.0, -39.24], atol=1e-4)
    assert_allclose(b.arms['leader'].wrench - b.arms['leader'].true_wrench, bias, atol=1e-12)
    reported = theirs.data.sensordata[theirs.cell.sensors]
    assert reported[2] > 39.0                      # MuJoCo's own sign is the other one


def test_efforts_are_clamped_at_the_torque_limits_by_the_actuators():
    config = PlantConfig(leader_torque_limits=(97.6, 186.4, 89.4, 24.2, 20.1, 3.0))
    plant = MujocoPlant(config)
    plant.reset()
    hold = plant.holding_torques()
    command = hold['leader'].copy()
    command[5] = 50.0
    state = plant.step(command, hold['follower'])
    assert state.arms['leader'].effort[5] == 3.0
    assert state.arms['leader'].at_limit.tolist() == [False] * 5 + [True]
    assert plant.data.actuator_force[5] == 3.0
    with pytest.raises(ValueError, match='finite'):
        plant.step(np.full(6, np.nan), hold['follower'])


@pytest.mark.parametrize('acting', [{'load_lift_time': 0.5},
                                    {'load_push': (0.0, 40.0, 0.0),
                                     'load_push_window': (0.02, 0.05)}])
def test_the_fixture_and_the_push_act_on_the_load_as_on_pinocchio_s(acting):
    """With the load on its fixture (lift-off over 0.5 s: the holding torques and the fixture
    throw it up) or a 40 N push, the same torques give both plants the same load motion
    within 10 (1 - d) of it, as the open-loop test, and the same wrist wrenches."""
    _, a, b = _held_on_both(PlantConfig(**acting), 200)
    motion = np.abs(a.load_twist).max()
    assert motion > 0.04
    assert np.abs(b.load_twist - a.load_twist).max() < 10 * (1 - WELD_SOLIMP[0]) * motion
    assert_allclose(b.arms['leader'].true_wrench, a.arms['leader'].true_wrench, atol=2e-2)


def test_the_protective_stop_holds_a_mujoco_cell():
    plant = PlantStepping(simulator_settings({'physics': 'mujoco', 'safety_stop_time': 0.002,
                                              'safety_position_error': 0.01}))
    efforts = plant.plant.holding_torques()
    q = plant.plant.state.arms['leader'].q
    plant.references.add(plant.state_stamp(), q + 0.2, np.zeros_like(q))
    stamp = plant.state_stamp()
    plant.offer('leader', stamp, efforts['leader'])
    tripped, commands = plant.protect(plant.offer('follower', stamp, efforts['follower']))
    assert tripped is not None and "the leader's following error" in tripped.reason
    assert commands == {'leader': None, 'follower': None}
    plant.advance(commands)
    assert type(plant.plant).__name__ == 'MujocoPlant'


def test_a_degenerate_link_away_from_the_base_is_refused(tmp_path):
    """A massless link 3 (its joint not on the fixed base): no body is exact, so none."""
    root = ElementTree.parse(puma560_urdf_path()).getroot()
    link3 = next(link for link in root.iter('link') if link.get('name') == 'link3')
    link3.find('inertial/mass').set('value', '0.0')
    path = tmp_path / 'broken.urdf'
    path.write_text(ElementTree.tostring(root, encoding='unicode'))
    config = PlantConfig(leader_arm=str(path))
    arms = {'leader': load_urdf(path, 'tool0', 'ft_sensor', prefix='leader_'),
            'follower': load_arm('puma560', 'follower_')}
    with pytest.raises(ConfigError, match="link 'link3'.*physical inertia in its URDF"):
        build_cell_model(config, arms)


def test_model_error_is_refused_on_mujoco():
    with pytest.raises(ConfigError, match='model_error is a knob of the pinocchio plant'):
        MujocoPlant(PlantConfig(physics='mujoco', model_error=0.1))


def test_without_mujoco_the_error_names_the_fix(monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)        # as if not installed
    with pytest.raises(ConfigError, match='scripts/setup.sh'):
        make_plant(PlantConfig(physics='mujoco'))
    assert type(make_plant(PlantConfig())).__name__ == 'DualArmPlant'
