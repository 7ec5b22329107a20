"""The closed-chain plant against physical invariants (no mocks: the real pinocchio model)."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from dualarm_control.estimation.regressor import split_parameter_vector
from dualarm_sim.drives import HoldSpec, hold_torque
from dualarm_sim.plant import DualArmPlant, LoadSpec, PlantConfig
from dualarm_sim.sensors import ForceTorqueSensor, SensorSpec

ROLES = ('leader', 'follower')


def sensor_wrench_in_world(plant, state, role, true=True):
    """Return (force, moment about the world origin) of a sensor's wrench, world axes."""
    arm = plant.arms[role]
    placement = arm.placement(state.arms[role].q, arm.sensor_frame)
    wrench = state.arms[role].true_wrench if true else state.arms[role].wrench
    force = placement.rotation @ wrench[:3]
    moment = placement.rotation @ wrench[3:] + np.cross(placement.translation, force)
    return force, moment


def test_energy_is_conserved_without_torque_or_gravity():
    """Semi-implicit Euler's energy error is first order in dt (3.4e-4 at 1 ms over this
    motion, 8.6e-5 at 0.25 ms): the invariant is checked at 0.1 ms, where it must hold."""
    plant = DualArmPlant(PlantConfig(gravity=(0.0, 0.0, 0.0), dt=1e-4))
    rng = np.random.default_rng(1)
    assert plant.reset(leader_qd=0.5 * rng.normal(size=6)) < 1e-12
    energy0 = plant.energy()
    assert energy0 > 0.1                                   # it really moves
    zero = np.zeros(6)
    closure, drift = 0.0, 0.0
    for k in range(20_000):                                # 2 s
        plant.step(zero, zero)
        if k % 100 == 0:
            closure = max(closure, plant.closure_errors().max())
            drift = max(drift, abs(plant.energy() - energy0) / energy0)
    assert drift < 1e-4
    assert closure < 1e-6
    assert np.abs(plant.state.arms['leader'].qd).max() > 0.05


def test_closure_is_held_at_the_default_step():
    plant = DualArmPlant(PlantConfig(gravity=(0.0, 0.0, 0.0)))
    plant.reset(leader_qd=0.5 * np.random.default_rng(1).normal(size=6))
    zero = np.zeros(6)
    worst = 0.0
    for _ in range(2000):
        plant.step(zero, zero)
        worst = max(worst, plant.closure_errors().max())
    assert worst < 1e-5


def test_sensors_weigh_the_load_at_rest():
    """At rest both wrenches, in world, sum to the weight m g acting at the centre of mass."""
    sigma = (0.5, 0.5, 0.5, 0.05, 0.05, 0.05)
    config = PlantConfig(leader_sensor=SensorSpec(noise_sigma=sigma),
                         follower_sensor=SensorSpec(noise_sigma=sigma), seed=7)
    plant = DualArmPlant(config)
    plant.reset()
    hold = plant.holding_torques()
    centre = plant.load_placement().translation
    weight = config.load.mass * np.asarray(config.gravity)
    forces, moments = [], []
    for _ in range(400):
        state = plant.step(hold['leader'], hold['follower'])
        total_force, total_moment = np.zeros(3), np.zeros(3)
        for role in ROLES:
            force, moment = sensor_wrench_in_world(plant, state, role, true=False)
            total_force += force
            total_moment += moment
        forces.append(total_force)
        moments.append(total_moment - np.cross(centre, total_force))   # about the CoM
    assert np.abs(plant.state.arms['leader'].qd).max() < 1e-9      # it stayed at rest
    # mean of 400 samples of two sensors: standard error 0.5 * sqrt(2 / 400) = 0.035 N
    assert_allclose(np.mean(forces, axis=0), weight, atol=0.2)
    assert_allclose(np.mean(moments, axis=0), np.zeros(3), atol=0.05)
    # and exactly, without the noise
    force = sum(sensor_wrench_in_world(plant, state, role)[0] for role in ROLES)
    assert_allclose(force, weight, atol=1e-6)


def test_torque_above_the_limit_is_clamped():
    limits = (97.6, 186.4, 89.4, 24.2, 20.1, 3.0)
    plant = DualArmPlant(PlantConfig(gravity=(0.0, 0.0, 0.0), leader_torque_limits=limits))
    plant.reset()
    command = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])
    state = plant.step(command, np.zeros(6))
    assert_allclose(state.arms['leader'].effort, [0, 0, 0, 0, 0, 3.0])
    assert_array_equal(state.arms['leader'].at_limit, [False] * 5 + [True])
    state = plant.step(-2 * command, np.array([0, 0, 0, 0, 0, 30.0]))
    assert state.arms['leader'].effort[5] == -3.0
    assert state.arms['follower'].effort[5] == 21.3            # the published limit


def test_same_seed_same_run():
    def run():
        spec = SensorSpec(noise_sigma=(1, 1, 1, 0.1, 0.1, 0.1), cutoff_hz=50.0)
        plant = DualArmPlant(PlantConfig(leader_sensor=spec, follower_sensor=spec, seed=3))
        plant.reset()
        hold = plant.holding_torques()
        states = [plant.step(hold['leader'] + 0.1 * k, hold['follower']) for k in range(50)]
        return np.array([np.concatenate([s.arms[r].q for r in ROLES]
                                        + [s.arms[r].wrench for r in ROLES]) for s in states])

    assert_array_equal(run(), run())


def test_sensor_model_bias_lowpass_noise():
    rng = np.random.default_rng(0)
    bias = (1.0, -2.0, 3.0, 0.1, -0.2, 0.3)
    lowpass = ForceTorqueSensor(SensorSpec(bias=bias, cutoff_hz=10.0), 1e-3, rng)
    lowpass.reset(np.zeros(6))
    step_input = np.ones(6)
    tau_steps = int(round(1.0 / (2 * np.pi * 10.0) / 1e-3))     # one time constant
    readings = [lowpass.measure(step_input) for _ in range(tau_steps)]
    assert_allclose(readings[-1] - bias, 1 - np.exp(-1), rtol=0.03)   # 63 % after tau
    noisy = ForceTorqueSensor(SensorSpec(noise_sigma=(0.5,) * 3 + (0.01,) * 3), 1e-3, rng)
    samples = np.array([noisy.measure(np.zeros(6)) for _ in range(4000)])
    assert_allclose(samples.std(axis=0), [0.5] * 3 + [0.01] * 3, rtol=0.05)


def test_bad_configuration_and_commands_are_refused():
    with pytest.raises(ValueError, match='mass'):
        LoadSpec(mass=-1.0)
    with pytest.raises(ValueError, match='triangle'):
        LoadSpec(inertia=((1.0, 0, 0), (0, 0.1, 0), (0, 0, 0.1)))
    with pytest.raises(ValueError, match='dt'):
        PlantConfig(dt=0.0)
    with pytest.raises(ValueError, match='load_push'):
        PlantConfig(load_push_window=(1.0, -0.1))
    with pytest.raises(ValueError, match='load_push'):
        PlantConfig(load_push=(np.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match='noise_sigma'):
        SensorSpec(noise_sigma=(1.0, 2.0))
    with pytest.raises(ValueError, match='leader_torque_limits'):
        DualArmPlant(PlantConfig(leader_torque_limits=(1.0, 2.0)))
    plant = DualArmPlant()
    plant.reset()
    before = plant.q.copy()
    with pytest.raises(ValueError, match='finite'):
        plant.step(np.array([np.nan, 0, 0, 0, 0, 0]), np.zeros(6))
    with pytest.raises(ValueError, match='finite'):
        plant.step(np.zeros(5), np.zeros(6))
    assert_array_equal(plant.q, before)                         # nothing was applied


def test_friction_dissipates_energy():
    plant = DualArmPlant(PlantConfig(gravity=(0.0, 0.0, 0.0), friction=True))
    plant.reset(leader_qd=0.5 * np.random.default_rng(1).normal(size=6))
    energies = [plant.energy()]
    zero = np.zeros(6)
    for _ in range(5):
        for _ in range(100):
            plant.step(zero, zero)
        energies.append(plant.energy())
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < 0.5 * energies[0]


def test_true_load_parameters_in_the_follower_sensor_frame():
    plant = DualArmPlant()
    plant.reset()
    mass, com, inertia, parameters = plant.true_load_parameters('follower')
    assert mass == 8.0
    # the follower grasps 0.25 m along the load's x from the side, its sensor z along the
    # load's -x: the centre of mass lies 0.25 m along the sensor's +z, and the load's
    # x inertia (0.02) is the sensor's z
    assert_allclose(com, [0.0, 0.0, 0.25], atol=1e-12)
    assert_allclose(inertia, np.diag([0.17, 0.17, 0.02]), atol=1e-12)
    back = split_parameter_vector(parameters)
    assert_allclose(back[1], com, atol=1e-12)
    # and the world agrees: sensor placement * com = the load's centre
    arm = plant.arms['follower']
    sensor = arm.placement(plant.state.arms['follower'].q, arm.sensor_frame)
    assert_allclose(sensor.act(com), plant.load_placement().translation, atol=1e-9)


def test_position_hold_pulls_back_and_brake_only_damps():
    plant = DualArmPlant()
    arm = plant.arms['leader']
    q = np.zeros(6)
    qd = np.ones(6)
    q_hold = np.full(6, 0.1)
    spec = HoldSpec('position', kp=100.0, kd=10.0)
    assert_allclose(hold_torque(arm, spec, q, qd, q_hold),
                    arm.gravity_torques(q) + 100.0 * 0.1 - 10.0)
    brake = HoldSpec('brake', kp=100.0, kd=10.0)
    assert_allclose(hold_torque(arm, brake, q, qd, q_hold), arm.gravity_torques(q) - 10.0)
    with pytest.raises(ValueError, match='hold mode'):
        HoldSpec('freewheel')


def test_the_shipped_parameters_file_is_the_default_cell():
    from pathlib import Path

    from dualarm_sim.scenario_check import node_section
    from dualarm_sim.simulator_parameters import simulator_settings

    path = Path(__file__).resolve().parents[1] / 'config' / 'plant_simulator.yaml'
    shipped = simulator_settings(node_section(path, 'plant_simulator'))
    default = simulator_settings({})
    assert shipped.clock_mode == default.clock_mode
    assert shipped.hold == default.hold
    for name in ('leader_base', 'follower_base', 'loadMleader_grasp', 'loadMfollower_grasp'):
        assert getattr(shipped.plant, name).isApprox(getattr(default.plant, name), 1e-12)
    assert_allclose(shipped.plant.follower_q_guess, default.plant.follower_q_guess, atol=1e-12)
    assert shipped.plant.load == default.plant.load
    assert shipped.plant.gravity == default.plant.gravity


def test_the_estimation_model_explains_the_simulated_sensors():
    """Eqs. 7-8 on the simulator's two sensors equal Eq. 19 with the true L.

    To 1e-5 with the load's own motion at the follower's grasp; within 2 % with the motion
    seen through the follower's kinematics, which differ from the load's by the closure's
    drift correction (Baumgarte accelerations, a simulation artefact of ~1e-6 m errors).
    A state's wrench and accelerations come from the start of its step, its positions and
    velocities from its end: the previous state's are used with them.
    """
    import pinocchio as pin

    from dualarm_control.estimation.regressor import combined_wrench, regressor

    plant = DualArmPlant()
    plant.reset(leader_qd=0.3 * np.random.default_rng(3).normal(size=6))
    hold = plant.holding_torques()
    _, _, _, parameters = plant.true_load_parameters('follower')
    follower, leader = plant.arms['follower'], plant.arms['leader']
    graspMload = plant.config.loadMfollower_grasp.inverse()
    previous, q_before, v_before = plant.state, plant.q.copy(), plant.v.copy()
    for _ in range(30):
        state = plant.step(hold['leader'], hold['follower'])
        fq = previous.arms['follower'].q
        sensor = follower.placement(fq, follower.sensor_frame)
        leader_sensor = leader.placement(previous.arms['leader'].q, leader.sensor_frame)
        followerMleader = sensor.actInv(leader_sensor)
        measured = combined_wrench(state.arms['leader'].true_wrench,
                                   state.arms['follower'].true_wrench,
                                   followerMleader.translation, followerMleader.rotation)
        # the load's own motion, moved to its follower grasp frame
        twist, acceleration = plant.load_motion(v_before, plant.acceleration)
        v_g = graspMload.act(pin.Motion(twist))
        a_g = graspMload.act(pin.Motion(acceleration))
        worldMgrasp = pin.XYZQUATToSE3(q_before[-7:]) * plant.config.loadMfollower_grasp
        gravity = worldMgrasp.rotation.T @ np.asarray(plant.config.gravity)
        linear = a_g.linear + np.cross(v_g.angular, v_g.linear)      # classical
        exact = regressor(linear, v_g.angular, a_g.angular, gravity) @ parameters
        assert_allclose(measured, exact, rtol=1e-5, atol=1e-3)   # closure error 1e-6 m x 75 N
        # through the follower's kinematics (what an estimator sees)
        fqd, fqdd = previous.arms['follower'].qd, state.arms['follower'].qdd
        twist_f = follower.frame_velocity(fq, fqd, follower.sensor_frame, 'local')
        acc_f = follower.frame_acceleration(fq, fqd, fqdd, follower.sensor_frame, 'local')
        seen = regressor(acc_f[:3], twist_f[3:], acc_f[3:],
                         sensor.rotation.T @ np.asarray(plant.config.gravity)) @ parameters
        assert np.linalg.norm(seen - measured) < 0.02 * np.linalg.norm(measured)
        previous, q_before, v_before = state, plant.q.copy(), plant.v.copy()


def state_arrays(state):
    """Return every number of a state, in one array (to compare states bit for bit)."""
    parts = [np.array([state.time, state.step]), state.load_pose.homogeneous.ravel(),
             state.load_twist]
    for role in ROLES:
        arm = state.arms[role]
        parts += [arm.q, arm.qd, arm.qdd, arm.effort, arm.at_limit, arm.wrench,
                  arm.true_wrench]
    return np.concatenate(parts)


def noisy_filtered_plant():
    spec = SensorSpec(noise_sigma=(0.5,) * 3 + (0.05,) * 3, bias=(1, 2, 3, 0.1, 0.2, 0.3),
                      cutoff_hz=200.0)
    return DualArmPlant(PlantConfig(leader_sensor=spec, follower_sensor=SensorSpec(
        noise_sigma=(0.2,) * 6, cutoff_hz=50.0), leader_torque_limits=(97.6, 186.4, 89.4,
                                                                       24.2, 20.1, 3.0)))


def test_a_state_read_late_is_the_state_read_at_once():
    """States are deferred: read many steps later (across the sensors' blocks of steps and
    a reset), a state's every number is that of a state read at its own step."""
    from dualarm_sim.plant import SENSOR_BLOCK

    eager, lazy = noisy_filtered_plant(), noisy_filtered_plant()
    read_at_once, kept = [], []
    for plant, keep in ((eager, read_at_once), (lazy, kept)):
        for leader_qd in (None, 0.2 * np.ones(6)):
            plant.reset(leader_qd=leader_qd)
            hold = plant.holding_torques()
            keep.append(plant.state if plant is lazy else state_arrays(plant.state))
            for k in range(SENSOR_BLOCK + 40):
                state = plant.step(hold['leader'] + (5.0 if k % 9 == 0 else 0.3),
                                   hold['follower'])
                keep.append(state if plant is lazy else state_arrays(state))
    # the oldest read last
    for state, expected in zip(reversed(kept), reversed(read_at_once), strict=True):
        assert_array_equal(state_arrays(state), expected)
    assert kept[1].arms['leader'].at_limit[5]                  # the clamp is seen, too


def test_advance_is_substeps_steps():
    stepped, advanced = noisy_filtered_plant(), noisy_filtered_plant()
    for plant in (stepped, advanced):
        plant.reset(leader_qd=0.1 * np.ones(6))
    hold = stepped.holding_torques()
    for k in range(30):
        leader, follower = hold['leader'] + 0.1 * k, hold['follower']
        for _ in range(4):
            state = stepped.step(leader, follower)
        assert_array_equal(state_arrays(advanced.advance(leader, follower, 4)),
                           state_arrays(state))
    assert_array_equal(advanced.q, stepped.q)
    assert_array_equal(advanced.acceleration, stepped.acceleration)


def test_a_deferred_state_copies_and_pickles_as_a_state():
    import dataclasses
    import pickle

    plant = noisy_filtered_plant()
    plant.reset()
    hold = plant.holding_torques()
    first = plant.step(hold['leader'], hold['follower'])
    second = plant.step(hold['leader'], hold['follower'])
    expected = state_arrays(first)
    assert_array_equal(state_arrays(pickle.loads(pickle.dumps(second))), state_arrays(second))
    moved = dataclasses.replace(first, time=9.0)
    assert moved.time == 9.0 and moved.arms['leader'].q is first.arms['leader'].q
    assert_array_equal(state_arrays(first), expected)
    with pytest.raises(AttributeError, match='no attribute'):
        first.wrench                                           # noqa: B018


@pytest.mark.parametrize('block', [1, 7, 256])
def test_a_sensor_bank_reads_as_its_sensors_one_after_the_other(block):
    """One rng, the sensors' draws in their order: the bank's readings are those of
    ForceTorqueSensors measured in turn, bit for bit, whatever mix of noise and filters,
    read at every step or later, across a reset with or without a starting wrench."""
    from dualarm_sim.sensors import SensorBank

    specs = (SensorSpec(noise_sigma=(0.5,) * 6, cutoff_hz=30.0, bias=(1.0,) * 6),
             SensorSpec(bias=(0.0, 1, 2, 3, 4, 5)),
             SensorSpec(cutoff_hz=80.0),
             SensorSpec(noise_sigma=(0.1,) * 3 + (0.0,) * 3))
    rng = np.random.default_rng(5)
    sensors = [ForceTorqueSensor(spec, 1e-3, rng) for spec in specs]
    bank = SensorBank(specs, 1e-3, np.random.default_rng(5), block)
    wrenches = np.random.default_rng(6).normal(size=(40, 24))
    recorded, expected = [], []
    for k, wrench in enumerate(wrenches):
        if k == 13:
            start = np.arange(24.0)
            bank.reset(start)
            for index, sensor in enumerate(sensors):
                sensor.reset(start[6 * index:6 * index + 6])
        elif k == 29:
            bank.reset()
            for sensor in sensors:
                sensor.reset()
        expected.append(np.concatenate([sensor.measure(wrench[6 * i:6 * i + 6])
                                        for i, sensor in enumerate(sensors)]))
        recorded.append(bank.record(wrench))
        if k % 5 == 0:
            assert_array_equal(bank.reading(recorded[-1]), expected[-1])
    for where, reading, wrench in zip(recorded, expected, wrenches, strict=True):
        assert_array_equal(bank.reading(where), reading)
        assert_array_equal(bank.true_wrench(where), wrench)
