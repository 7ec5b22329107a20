"""The load estimator's accuracy on the simulated cell, with real wrist-sensor noise.

The default cell (two PUMA 560s, a bar held at two points 0.5 m apart, gravity on) runs the
default excitation trajectory in one Python loop (dualarm_sim.closed_loop: plant, leader
and follower laws, no ROS) with sensor noise sigma 0.05 N and 0.002 N m per axis at 1 kHz;
every state goes to the estimator as the node would give it. With ``spike_fraction``,
that fraction of the readings (from sample 100 on) gets a 200 N spike on one force axis of
one sensor (drawn with ``seed``). scripts/bench_estimation.py prints and writes the figures.
"""

import statistics
import time

import numpy as np

from dualarm_control.arm_description import load_arm
from dualarm_control.estimation.estimate import Sample, estimate_errors
from dualarm_control.estimation.estimate_status import STATUS_NAMES
from dualarm_control.estimation.estimator_settings import EstimatorSettings
from dualarm_control.estimation.online_estimator import LoadEstimator
from dualarm_control.exchange import to_nanoseconds
from dualarm_control.trajectory import (
    EXCITATION_AMPLITUDES,
    EXCITATION_FREQUENCIES,
    EXCITATION_PHASES,
    PAPER_Q_I_DEG,
    ExcitationTrajectory,
)
from dualarm_sim.closed_loop import run_closed_loop
from dualarm_sim.plant import DualArmPlant, LoadSpec, PlantConfig
from dualarm_sim.sensors import SensorSpec

NOISE = (0.05, 0.05, 0.05, 0.002, 0.002, 0.002)      # [N, N m] per axis
SPIKE = 200.0                                          # [N]


def accuracy_figures(mass_kg: float, duration: float, seed: int, spike_fraction: float,
                     outlier_gate: float) -> dict:
    """Run the excitation, estimate, and return the figures against the simulator's truth.

    The errors of mass, centre of mass and inertia (relative Frobenius norm of I_c), the
    mass error over its reported standard deviation, the covariance inflation for serial
    correlation, the samples skipped as outliers or saturated, the time until the mass stays
    within 1 %, the condition number, and the estimator's cost per sample (wall and thread
    CPU time: the CPU time does not count waiting for a busy machine's cores).

    :param mass_kg: the load's mass [kg] (its inertia scaled with it)
    :param duration: the excitation [s]
    :param seed: the sensor noise's seed
    :param spike_fraction: the fraction of readings with a 200 N spike [1]
    :param outlier_gate: the estimator's chi-square gate; inf: off [1]
    """
    scale = mass_kg / LoadSpec().mass
    load = LoadSpec(mass=mass_kg, inertia=tuple(tuple(scale * v for v in row)
                                                for row in LoadSpec().inertia))
    config = PlantConfig(load=load, leader_sensor=SensorSpec(noise_sigma=NOISE),
                         follower_sensor=SensorSpec(noise_sigma=NOISE), seed=seed)
    trajectory = ExcitationTrajectory(np.deg2rad(PAPER_Q_I_DEG), EXCITATION_AMPLITUDES,
                                      EXCITATION_FREQUENCIES, EXCITATION_PHASES,
                                      duration, min(1.0, duration / 4))
    estimator = LoadEstimator(
        load_arm(config.leader_arm, 'leader_', base_placement=config.leader_base,
                 gravity=config.gravity),
        load_arm(config.follower_arm, 'follower_', base_placement=config.follower_base,
                 gravity=config.gravity),
        EstimatorSettings(dt=config.dt, wrench_delay=config.dt / 2, leader_noise_sigma=NOISE,
                          follower_noise_sigma=NOISE, outlier_gate=outlier_gate))
    mass, com, inertia, _ = DualArmPlant(config).true_load_parameters('follower')
    costs, cpu_costs, history = [], [], []
    spikes = np.random.default_rng([seed, 5])

    def take(state) -> None:
        leader, follower = state.arms['leader'], state.arms['follower']
        readings = leader.wrench.copy(), follower.wrench.copy()
        if state.step >= 100 and spikes.random() < spike_fraction:
            readings[spikes.integers(2)][spikes.integers(3)] += spikes.choice([-SPIKE, SPIKE])
        sample = Sample(to_nanoseconds(state.time), leader.q, leader.qd, follower.q,
                        follower.qd, *readings)
        start, cpu_start = time.perf_counter(), time.thread_time()
        if estimator.add(sample):
            estimator.latest_parameters()
            cpu_costs.append(time.thread_time() - cpu_start)
            costs.append(time.perf_counter() - start)
            if state.step % 10 == 0:
                history.append((state.time, estimator.latest_parameters()[0]))

    loop = run_closed_loop(config, trajectory, duration, take)
    estimate = estimator.estimate()
    errors = estimate_errors(estimate.mass, estimate.com, estimate.inertia, mass, com, inertia)
    outside = [t for t, m in history if not abs(m - mass) <= 0.01 * mass]
    figures = {
        'mass_true_kg': mass,
        'mass_kg': estimate.mass,
        'mass_error_rel': errors['mass_rel'],
        'mass_std_kg': float(estimate.std[0]),
        'mass_error_over_std': (estimate.mass - mass) / float(estimate.std[0]),
        'covariance_inflation': estimate.covariance_inflation,
        'com_error_mm': errors['com_mm'],
        'inertia_error_rel': errors['inertia_rel'],
        'projected': estimate.projected,
        'time_to_mass_within_1pct_s': (max(outside) + 0.01) if outside else history[0][0],
        'condition_number': estimate.condition_number,
        'samples': estimate.samples,
        'rejected_outliers': estimate.rejected_outliers,
        'rejected_saturated': estimate.rejected_saturated,
        'status': STATUS_NAMES[estimate.status],
        'residual_rms': estimate.residual_rms.tolist(),
        'estimator_sample_us_median': 1e6 * statistics.median(costs),
        'estimator_sample_cpu_us_median': 1e6 * statistics.median(cpu_costs),
        'leader_torque_over_limit_max': loop['leader_torque_over_limit_max'],
        'excitation_s': duration,
        'noise_sigma': list(NOISE),
    }
    return figures
