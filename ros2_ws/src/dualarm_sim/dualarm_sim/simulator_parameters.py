"""The simulator's parameters as data (no ROS): specs with units, and the settings they make.

The node declares :data:`SIMULATOR_PARAMETERS`; tests and scripts build the same plant from a
scenario file with :func:`simulator_settings`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from dualarm_control.config import ConfigError, ParameterSpec, floats, resolve
from dualarm_control.exchange import CLOCK_MODES, control_period_parameter, substeps
from dualarm_control.trajectory import PAPER_Q_I_DEG
from dualarm_sim.drives import HOLD_MODES, HoldSpec
from dualarm_sim.physics import PHYSICS
from dualarm_sim.plant import ARM_ROLES, LoadSpec, PlantConfig
from dualarm_sim.safety import SafetyLimits, safety_limits, safety_parameters
from dualarm_sim.sensors import SensorSpec


def _xyz_rpy(placement: pin.SE3) -> tuple[list[float], list[float]]:
    return (placement.translation.tolist(), pin.rpy.matrixToRpy(placement.rotation).tolist())


def _placement(xyz, rpy) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*floats(rpy)), np.asarray(floats(xyz)))


def _substeps_problem(dt: float, control_period: float) -> str | None:
    """Return why ``control_period`` is not a whole number of ``dt`` (exchange.substeps)."""
    try:
        substeps(float(control_period), float(dt))
    except ValueError as error:
        return str(error)
    return None


def _specs() -> tuple[ParameterSpec, ...]:
    plant, hold = PlantConfig(), HoldSpec()
    specs = [
        ParameterSpec('clock_mode', 'lockstep',
                      "'lockstep' (step when both commands are in) or 'realtime'",
                      choices=CLOCK_MODES),
        ParameterSpec('dt', plant.dt, "physics step: the integrator's and the sensors' [s]",
                      1e-5, 0.1, relation=(('control_period',), _substeps_problem)),
        control_period_parameter(),
        ParameterSpec('autostart', True,
                      'step as soon as commands come; false: wait for the /sim/start service '
                      '(a graph starter calls it once every node is seen) [bool]'),
        ParameterSpec('duration', 0.0,
                      'stop stepping after this much simulated time [s]; 0: never', 0.0, 1e9),
        ParameterSpec('seed', plant.seed, 'seed of the sensor noise [1]', 0, 2 ** 31 - 1),
        ParameterSpec('physics', plant.physics,
                      "the engine that steps the cell: 'pinocchio' or 'mujoco' (an independent "
                      'physics built from the same URDFs; docs/physics.md)', choices=PHYSICS),
        ParameterSpec('model_error', plant.model_error,
                      "spread of the plant's link masses, centres of mass and inertias about "
                      "the URDF's, each scaled by 1 + U(-spread, spread) [1]; 0: none",
                      0.0, 0.9),
        ParameterSpec('model_error_seed', plant.model_error_seed,
                      'seed of the model error draw [1]', 0, 2 ** 31 - 1),
        ParameterSpec('leader_arm', plant.leader_arm,
                      "leader arm: 'puma560', 'ur5', 'panda' or a URDF path"),
        ParameterSpec('follower_arm', plant.follower_arm, 'follower arm, as leader_arm'),
    ]
    for role in ARM_ROLES:
        base_xyz, base_rpy = _xyz_rpy(getattr(plant, f'{role}_base'))
        grasp_xyz, grasp_rpy = _xyz_rpy(getattr(plant, f'loadM{role}_grasp'))
        sensor = getattr(plant, f'{role}_sensor')
        specs += [
            ParameterSpec(f'{role}_base_xyz', base_xyz, f'{role} base origin in world [m]',
                          lengths=(3,)),
            ParameterSpec(f'{role}_base_rpy', base_rpy,
                          f'{role} base orientation in world, roll-pitch-yaw [rad]',
                          lengths=(3,)),
            ParameterSpec(f'{role}_grasp_xyz', grasp_xyz,
                          f'{role} sensor frame origin in the load frame [m]', lengths=(3,)),
            ParameterSpec(f'{role}_grasp_rpy', grasp_rpy,
                          f'{role} sensor frame orientation in the load frame [rad]',
                          lengths=(3,)),
            ParameterSpec(f'{role}_torque_limits', [],
                          f"{role} joint torque limits [N m]; empty: the arm's", 1e-9, 1e6),
            ParameterSpec(f'{role}_sensor_noise_sigma', list(sensor.noise_sigma),
                          f'{role} F/T sensor noise, std per axis [N, N, N, N m, N m, N m]',
                          0.0, 1e6, lengths=(6,)),
            ParameterSpec(f'{role}_sensor_bias', list(sensor.bias),
                          f'{role} F/T sensor constant bias [N, N m]', lengths=(6,)),
            ParameterSpec(f'{role}_sensor_cutoff_hz', sensor.cutoff_hz,
                          f'{role} F/T sensor first-order low-pass cut-off [Hz]; 0: none',
                          0.0, 1e6),
        ]
    specs += [
        ParameterSpec('load_mass', plant.load.mass, 'load mass [kg]', 1e-6, 1e4),
        ParameterSpec('load_inertia', np.asarray(plant.load.inertia, float).ravel().tolist(),
                      'load inertia about its centre of mass, row-major 3x3 [kg m^2]',
                      lengths=(9,)),
        ParameterSpec('gravity', list(plant.gravity), 'gravity in world [m/s^2]; zeros: off',
                      lengths=(3,)),
        ParameterSpec('friction', plant.friction, 'joint friction from the drive data [bool]'),
        ParameterSpec('load_lift_time', plant.load_lift_time,
                      'the load starts on a fixture carrying its weight; the arms take it '
                      'over within this time (0: from t = 0, a step) [s]', 0.0, 1e3),
        ParameterSpec('load_push', list(plant.load_push),
                      'a bump against the load (a collision): this force at its centre of '
                      'mass, world axes, as a half sine over load_push_window [N]',
                      lengths=(3,)),
        ParameterSpec('load_push_window', list(plant.load_push_window),
                      "the bump's start and duration (0: none) [s]", lengths=(2,)),
        ParameterSpec('baumgarte_omega', plant.baumgarte_omega,
                      'closure drift correction bandwidth [rad/s]', 0.0, 1e5),
        ParameterSpec('leader_initial_q', np.deg2rad(PAPER_Q_I_DEG).tolist(),
                      'leader joint positions at start [rad] (default q_i of Eq. 47)'),
        ParameterSpec('follower_initial_q_guess', list(plant.follower_q_guess or ()),
                      'start of the follower inverse kinematics [rad]; empty: the leader q'),
        ParameterSpec('timing_probe', False,
                      'realtime: also time the supervisor (subscribe /leader/tracking and '
                      '/follower/compensation_wrench) for /sim/status timing [bool]'),
        ParameterSpec('command_timeout', 0.1,
                      'realtime: command age after which the drives hold [s]', 1e-4, 1e3),
        ParameterSpec('lockstep_timeout', 2.0,
                      'lockstep: wall time waiting for a command before the drives hold [s]',
                      1e-3, 1e6),
        ParameterSpec('hold_mode', hold.mode,
                      "drives without a command: 'position' hold or 'brake'",
                      choices=HOLD_MODES),
        ParameterSpec('hold_kp', hold.kp, 'position-hold stiffness [N m/rad]', 0.0, 1e6),
        ParameterSpec('hold_kd', hold.kd, 'hold damping [N m s/rad]', 0.0, 1e6),
    ]
    return tuple(specs) + safety_parameters()


SIMULATOR_PARAMETERS = _specs()


@dataclass(frozen=True)
class SimulatorSettings:
    """Everything the plant_simulator node runs with, read once at start."""

    clock_mode: str
    timing_probe: bool
    control_period: float   # [s] between two states published (a whole number of dt)
    substeps: int           # physics steps of dt in one control period
    autostart: bool
    duration: float
    command_timeout: float
    lockstep_timeout: float
    leader_initial_q: tuple[float, ...]
    hold: HoldSpec
    plant: PlantConfig
    safety: SafetyLimits


def simulator_settings(values: Mapping[str, Any]) -> SimulatorSettings:
    """Check ``values`` (missing ones take their defaults) and build the settings."""
    p = resolve(SIMULATOR_PARAMETERS, values)
    try:
        load = LoadSpec(mass=float(p['load_mass']),
                        inertia=tuple(map(tuple, np.reshape(floats(p['load_inertia']),
                                                            (3, 3)))))
    except ValueError as error:
        raise ConfigError(f'parameters load_mass / load_inertia: {error}') from error
    try:
        plant = PlantConfig(
            leader_arm=p['leader_arm'], follower_arm=p['follower_arm'],
            leader_base=_placement(p['leader_base_xyz'], p['leader_base_rpy']),
            follower_base=_placement(p['follower_base_xyz'], p['follower_base_rpy']),
            load=load,
            loadMleader_grasp=_placement(p['leader_grasp_xyz'], p['leader_grasp_rpy']),
            loadMfollower_grasp=_placement(p['follower_grasp_xyz'], p['follower_grasp_rpy']),
            gravity=floats(p['gravity']), dt=float(p['dt']),
            baumgarte_omega=float(p['baumgarte_omega']),
            leader_torque_limits=floats(p['leader_torque_limits']) or None,
            follower_torque_limits=floats(p['follower_torque_limits']) or None,
            friction=bool(p['friction']), load_lift_time=float(p['load_lift_time']),
            load_push=floats(p['load_push']), load_push_window=floats(p['load_push_window']),
            follower_q_guess=floats(p['follower_initial_q_guess']) or None,
            leader_sensor=SensorSpec(floats(p['leader_sensor_noise_sigma']),
                                     floats(p['leader_sensor_bias']),
                                     float(p['leader_sensor_cutoff_hz'])),
            follower_sensor=SensorSpec(floats(p['follower_sensor_noise_sigma']),
                                       floats(p['follower_sensor_bias']),
                                       float(p['follower_sensor_cutoff_hz'])),
            seed=int(p['seed']), physics=p['physics'], model_error=float(p['model_error']),
            model_error_seed=int(p['model_error_seed']))
    except ValueError as error:
        raise ConfigError(f'plant parameters: {error}') from error
    try:
        count = substeps(float(p['control_period']), plant.dt)
    except ValueError as error:
        raise ConfigError(f"parameter 'control_period': {error}") from error
    return SimulatorSettings(
        clock_mode=p['clock_mode'], timing_probe=bool(p['timing_probe']),
        control_period=float(p['control_period']),
        substeps=count, autostart=bool(p['autostart']),
        duration=float(p['duration']),
        command_timeout=float(p['command_timeout']),
        lockstep_timeout=float(p['lockstep_timeout']),
        leader_initial_q=floats(p['leader_initial_q']),
        hold=HoldSpec(p['hold_mode'], float(p['hold_kp']), float(p['hold_kd'])), plant=plant,
        safety=safety_limits(p))
