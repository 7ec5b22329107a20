"""The core's speed figures, measured in this process: plant, estimator, supervisor, twin, bag.

Each figure is the median of repeats (:func:`core_figures` names them):
  plant_steps_per_s   core plant steps per second at a 1 ms step (8 kg load, gravity,
                      holding torques, sensor noise on): target >= 20,000 (20x real time);
                      mujoco_plant_steps_per_s the same cell on MuJoCo (docs/physics.md)
  estimator_update_us the recursive estimator's update per sample: one QR of
                      [R; 6 whitened rows], the residual ring, and the solve for L (16
                      unknowns): target <= 50
  estimator_sample_us a whole sample of the load estimator (kinematics, Eqs. 7-8 and 19,
                      whitening, update)
  estimator_batch_1e6_s batch least squares (estimation.least_squares.batch_estimate) over
                      10^6 samples (6e6 x 10 rows): target <= 2 s;
                      estimator_batch_1e6_one_blas_thread_s
                      the same with OPENBLAS_NUM_THREADS=1
  compensation_step_us the supervisor's step (supervisor.Supervisor.step) under Strategy 2
                      (saturation, with the follower's capacity) and, as
                      strategy1_step_us, under Strategy 1 (F0 along the plan, the split)
  lockstep_inprocess_rtf every node's law in one loop (closed_loop.run_scenario, paper
                      scenario, Strategy 1, estimator included): the ceiling of the graph
  bag_write_msgs_per_s, bag_read_msgs_per_s  bag.py writing and reading JointState
                      messages (CDR, 6 joints) in the rosbag2 MCAP profile
  cdr_<type>_encode_us, cdr_<type>_decode_us  a loop message (joint_state: 6 joints;
                      wrench_stamped) to and from CDR by transport/cdr.py's codec, what every
                      node's DDS endpoint does; rclpy_<type>_serialize_us and
                      rclpy_<type>_deserialize_us the same by rclpy (its typed path)
"""

import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from dualarm_sim.physics import make_plant
from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.sensors import SensorSpec


def bench_plant(steps: int, repeats: int, physics: str = 'pinocchio') -> float:
    """Return the median plant steps per second over ``repeats`` runs of ``steps``."""
    spec = SensorSpec(noise_sigma=(0.5,) * 3 + (0.05,) * 3, cutoff_hz=200.0)
    plant = make_plant(PlantConfig(dt=1e-3, leader_sensor=spec, follower_sensor=spec,
                                   physics=physics))
    rates = []
    for _ in range(repeats):
        plant.reset()
        hold = plant.holding_torques()
        leader, follower = hold['leader'] + 0.5, hold['follower']
        start = time.perf_counter()
        for _ in range(steps):
            plant.step(leader, follower)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def bench_estimator(samples: int, repeats: int) -> tuple[float, float]:
    """Return the median [us] of the recursive update alone and of a whole sample."""
    import numpy as np
    import pinocchio as pin

    from dualarm_control.arm_description import load_arm
    from dualarm_control.config import DEFAULT_BASE_XYZ
    from dualarm_control.estimation.estimate import Sample
    from dualarm_control.estimation.online_estimator import LoadEstimator

    rng = np.random.default_rng(0)
    estimator = LoadEstimator(load_arm('puma560', 'leader_'), load_arm(
        'puma560', 'follower_',
        base_placement=pin.SE3(np.eye(3), np.array(DEFAULT_BASE_XYZ['follower']))))
    q_l, q_f = rng.normal(size=6), rng.normal(size=6)
    data = [Sample(k * 1_000_000, q_l, rng.normal(size=6), q_f, rng.normal(size=6),
                   rng.normal(size=6), rng.normal(size=6)) for k in range(samples)]
    augmented = rng.normal(size=(6, 17))        # [W_i E | y_i], 16 unknowns
    updates, whole = [], []
    for _ in range(repeats):
        estimator.reset()
        start = time.perf_counter()
        for sample in data:
            estimator.add(sample)
        whole.append((time.perf_counter() - start) / samples * 1e6)
        start = time.perf_counter()
        for _ in range(samples):
            estimator._accumulate(augmented, augmented)  # noqa: SLF001 - the update alone
            estimator.latest_parameters()
        updates.append((time.perf_counter() - start) / samples * 1e6)
    return statistics.median(updates), statistics.median(whole)


def bench_batch(samples: int, repeats: int) -> float:
    """Return the median seconds of batch_estimate over ``samples`` synthetic samples."""
    import numpy as np

    from dualarm_control.estimation.least_squares import batch_estimate

    rng = np.random.default_rng(1)
    regressors = rng.normal(size=(samples, 6, 10))
    wrenches = regressors @ rng.normal(size=10) + 0.01 * rng.normal(size=(samples, 6))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        batch_estimate(regressors, wrenches)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bench_batch_one_thread(samples: int, repeats: int) -> float:
    """Return :func:`bench_batch` in a fresh process whose BLAS uses one thread."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1', OMP_NUM_THREADS='1',
               MKL_NUM_THREADS='1')
    code = ('from dualarm_sim.benchmarks.core_benchmarks import bench_batch; '
            f'print(bench_batch({samples}, {repeats}))')
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, check=True, timeout=600)
    return float(result.stdout.split()[-1])


def bench_supervisor(steps: int, repeats: int) -> tuple[float, float]:
    """Return the median [us] of one supervisor step: Strategy 2, then Strategy 1."""
    import numpy as np

    from dualarm_control.arm_description import load_arm
    from dualarm_control.distribution.load_sharing import KnownLoad
    from dualarm_control.supervisor import (
        Supervisor,
        SupervisorInputs,
        SupervisorSettings,
        TrackingInput,
    )

    plant = DualArmPlant()
    plant.reset()
    config = plant.config
    leader = load_arm('puma560', 'leader_', base_placement=config.leader_base)
    follower = load_arm('puma560', 'follower_', base_placement=config.follower_base)
    q1, q2 = plant.state.arms['leader'].q, plant.state.arms['follower'].q
    rng = np.random.default_rng(2)
    qd1, qd2 = rng.normal(scale=0.1, size=6), rng.normal(scale=0.1, size=6)
    tracking = TrackingInput(np.array([0.0, 0.0, -1e-3]), leader.torque_limits * 0.95,
                             leader.torque_limits, np.zeros(6, bool))
    results = []
    for strategy in ('force_compensation', 'load_estimation'):
        supervisor = Supervisor(leader, follower, SupervisorSettings(strategy=strategy))
        supervisor.set_load(KnownLoad(8.0, np.array([0.0, 0.0, 0.25]), np.eye(3) * 0.1))
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            for k in range(steps):
                supervisor.step(SupervisorInputs(k * 1_000_000, q1, qd1, q1, qd1, tracking, q2,
                                                 qd2, np.zeros(6), np.zeros(6)))
            times.append((time.perf_counter() - start) / steps * 1e6)
        results.append(statistics.median(times))
    return results[0], results[1]


def bench_inprocess(duration: float, strategy: str = 'load_estimation') -> float:
    """Return the real-time factor of the whole cell's laws in one loop (run_scenario)."""
    from dualarm_control.arm_description import share_dir
    from dualarm_sim.closed_loop import run_scenario, scenario_values

    values = scenario_values(share_dir() / 'scenarios' / 'paper_section4.yaml')
    start = time.perf_counter()
    run_scenario(values, duration=duration, strategy=strategy)
    return duration / (time.perf_counter() - start)


def bench_bag(messages: int, repeats: int) -> tuple[float, float]:
    """Return the median messages per second of writing and of reading a bag."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from dualarm_sim.bringup.bag import BagWriter, read_messages

    msg = JointState(name=[f'leader_joint_{j}' for j in range(1, 7)],
                     position=[0.1] * 6, velocity=[0.2] * 6, effort=[0.3] * 6)
    data = serialize_message(msg)
    writes, reads = [], []
    with tempfile.TemporaryDirectory() as folder:
        for r in range(repeats):
            path = Path(folder) / f'bench{r}.mcap'
            start = time.perf_counter()
            writer = BagWriter(path)
            writer.add_topic('/leader/joint_states', 'sensor_msgs/msg/JointState')
            for k in range(messages):
                writer.write('/leader/joint_states', data, k * 1_000_000)
            writer.close()
            writes.append(messages / (time.perf_counter() - start))
            start = time.perf_counter()
            count = sum(1 for _ in read_messages(path))
            reads.append(count / (time.perf_counter() - start))
    return statistics.median(writes), statistics.median(reads)


def bench_cdr(calls: int, repeats: int) -> dict[str, float]:
    """Return the median us per call of the codecs and of rclpy, both ways, per loop type."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from dualarm_control.transport import cdr

    joints = [f'leader_joint_{j}' for j in range(1, 7)]
    samples = {'joint_state': JointState(name=joints, position=[0.1] * 6, velocity=[0.2] * 6,
                                         effort=[0.3] * 6),
               'wrench_stamped': WrenchStamped()}
    samples['wrench_stamped'].header.frame_id = 'leader_ft_sensor'
    figures = {}
    for name, msg in samples.items():
        codec, data = cdr.codec_for(type(msg)), serialize_message(msg)
        for key, call, argument in (
                (f'cdr_{name}_encode_us', codec.encode, (msg,)),
                (f'cdr_{name}_decode_us', codec.decode, (data,)),
                (f'rclpy_{name}_serialize_us', serialize_message, (msg,)),
                (f'rclpy_{name}_deserialize_us', deserialize_message, (data, type(msg)))):
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                for _ in range(calls):
                    call(*argument)
                times.append((time.perf_counter() - start) / calls * 1e6)
            figures[key] = statistics.median(times)
    return figures


def core_figures(quick: bool, repeats: int) -> dict:
    """Return the core's figures, measured in this process."""
    steps = 2000 if quick else 10_000
    figures = {'plant_steps_per_s': bench_plant(steps, repeats)}
    figures['plant_real_time_factor_at_1ms'] = figures['plant_steps_per_s'] * 1e-3
    figures['mujoco_plant_steps_per_s'] = bench_plant(steps, repeats, 'mujoco')
    update, whole = bench_estimator(500 if quick else 2000, repeats)
    figures['estimator_update_us'] = update
    figures['estimator_sample_us'] = whole
    figures['estimator_batch_1e6_s'] = bench_batch(1_000_000, 1 if quick else 3)
    figures['estimator_batch_1e6_one_blas_thread_s'] = bench_batch_one_thread(
        1_000_000, 1 if quick else 3)
    strategy2, strategy1 = bench_supervisor(300 if quick else 1000, repeats)
    figures['compensation_step_us'] = strategy2
    figures['strategy1_step_us'] = strategy1
    figures['lockstep_inprocess_rtf'] = bench_inprocess(1.0 if quick else 3.9)
    write, read = bench_bag(20_000 if quick else 100_000, repeats)
    figures['bag_write_msgs_per_s'] = write
    figures['bag_read_msgs_per_s'] = read
    figures.update(bench_cdr(2000 if quick else 20_000, repeats))
    return figures
