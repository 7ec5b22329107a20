#!/usr/bin/env python3
"""Print the project's speed figures and write them as JSON.

    python scripts/bench.py [--quick] [--json out/bench.json] [--only core,graph]
                            [--graph-duration S] [--repeats N] [--env KEY=VALUE ...]
                            [--baseline GIT_REF]

Each figure is the median of repeats, measured in this one run (compare ratios, not
absolute numbers, across machines; on a shared machine compare runs made back to back).
--quick takes about 3 minutes. Figures:

The whole graph (scripts/run_cell.py, paper scenario, Strategy 2, --no-record, a private
ROS domain; the run's own figures, start-up excluded):
  lockstep_composed_rtf    lockstep at a 1 ms control period, every node in one process on
                           one executor (--composed): simulated over wall time; target >= 1
  lockstep_processes_rtf   the same with the five nodes as separate processes
  lockstep_*_steps_per_s   the same as control steps per wall second
  lockstep_*_over_inprocess  each over the twin's (closed_loop.run_scenario, the same
                           scenario and strategy, measured between the graph runs): what the
                           graph's transport costs, as a ratio that the machine's hour keeps
  realtime_rate_hz         --realtime at the five processes' default rate (250 Hz): the
                           steps the plant achieved per second
  realtime_period_p50_ms, realtime_period_p99_ms  its wall-clock step period
  realtime_jitter_p50_ms, realtime_jitter_p99_ms  the period's deviation from the control
                           period
  realtime_late_fraction   steps that used a late command (one answering an older state) or
                           none (the drives held), the worse arm; realtime_late_by_arm each
  realtime_composed_*      the same with every node in one process (--composed --realtime,
                           1 kHz)
  realtime_{processes,composed}_{1000,500,250}hz  {'rate_over_target', 'late_fraction'} of
                           --realtime --rate HZ runs: the rate the graph keeps at each
  node_rss_mb              each node process's peak resident memory (VmHWM, read by the
                           starter just before it stopped the node) in the processes run;
                           target <= 150 each; composed_rss_mb the composed run's one process
  node_pss_mb              each node's proportional set size at that moment: RSS with the
                           pages of shared libraries (pinocchio, rclpy, numpy: ~90 MB of
                           each RSS) divided among the processes that map them
The core, in this process:
  plant_steps_per_s   core plant steps per second at a 1 ms step (8 kg load, gravity,
                      holding torques, sensor noise on): target >= 20,000 (20x real time)
  estimator_update_us the recursive estimator's update per sample: one QR of
                      [R; 6 whitened rows], the residual ring, and the solve for L (16
                      unknowns): target <= 50
  estimator_sample_us a whole sample of the load estimator (kinematics, Eqs. 7-8 and 19,
                      whitening, update)
  estimator_batch_1e6_s batch least squares (estimation.batch_estimate) over 10^6 samples
                      (6e6 x 10 rows): target <= 2 s; estimator_batch_1e6_one_blas_thread_s
                      the same with OPENBLAS_NUM_THREADS=1 (on 2 busy cores OpenBLAS's
                      second thread made it several times slower, not faster)
  compensation_step_us the supervisor's step (supervisor.Supervisor.step) under Strategy 2
                      (saturation, with the follower's capacity) and, as
                      strategy1_step_us, under Strategy 1 (F0 along the plan, the split)
  lockstep_inprocess_rtf every node's law in one loop (closed_loop.run_scenario, paper
                      scenario, Strategy 1, estimator included): the ceiling of the graph
  bag_write_msgs_per_s, bag_read_msgs_per_s  bag.py writing and reading JointState
                      messages (CDR, 6 joints) in the rosbag2 MCAP profile
  cdr_<type>_encode_us, cdr_<type>_decode_us  a loop message (joint_state: 6 joints;
                      wrench_stamped) to and from CDR by nodes/cdr.py's codec, what every
                      node's DDS endpoint does; rclpy_<type>_serialize_us and
                      rclpy_<type>_deserialize_us the same by rclpy (its typed path)

--baseline GIT_REF measures the same figures of another commit (e.g. the one before a
change) in the same run: it is checked out into out/bench-baseline/<commit> (a git worktree
on this venv, built once by its scripts/setup.sh), its core figures are its own bench.py's,
and its graph runs alternate with this checkout's (baseline, current, baseline, ...), so
both see the same machine load. The JSON gets ``baseline`` (its figures) and ``speedup``
(current over baseline for rates, baseline over current for times).

--env KEY=VALUE goes to the graph's processes, e.g. DUALARM_EXECUTOR=single (rclpy's
SingleThreadedExecutor instead of the EventsExecutor, see nodes/runner.py),
DUALARM_CDR=rclpy (rclpy's message conversions on DDS instead of nodes/cdr.py's codecs) or
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (the starter's default is its Fast DDS profile, UDP
on 127.0.0.1 under SYSTEM_DEFAULT; under LOCALHOST rmw_fastrtps would add shared memory).
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from dualarm_sim.plant import DualArmPlant, PlantConfig
from dualarm_sim.sensors import SensorSpec

ROOT = Path(__file__).resolve().parents[1]
RUN_CELL = ROOT / 'scripts' / 'run_cell.py'
GROUPS = ('core', 'graph')


def bench_plant(steps: int, repeats: int) -> float:
    """Return the median plant steps per second over ``repeats`` runs of ``steps``."""
    spec = SensorSpec(noise_sigma=(0.5,) * 3 + (0.05,) * 3, cutoff_hz=200.0)
    plant = DualArmPlant(PlantConfig(dt=1e-3, leader_sensor=spec, follower_sensor=spec))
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

    from dualarm_control.arm_model import load_arm
    from dualarm_control.load_estimator import LoadEstimator, Sample

    rng = np.random.default_rng(0)
    estimator = LoadEstimator(load_arm('puma560', 'leader_'), load_arm(
        'puma560', 'follower_', base_placement=pin.SE3(np.eye(3), np.array([0.8, 0.0, 0.3]))))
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

    from dualarm_control.estimation import batch_estimate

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
    code = (f'import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench; '
            f'print(bench.bench_batch({samples}, {repeats}))')
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, check=True, timeout=600)
    return float(result.stdout.split()[-1])


def bench_supervisor(steps: int, repeats: int) -> tuple[float, float]:
    """Return the median [us] of one supervisor step: Strategy 2, then Strategy 1."""
    import numpy as np

    from dualarm_control.arm_model import load_arm
    from dualarm_control.distribution.load_sharing import KnownLoad
    from dualarm_control.supervisor import Supervisor, SupervisorSettings, TrackingInput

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
                supervisor.step(k * 1_000_000, q1, qd1, q1, qd1, tracking, q2, qd2, np.zeros(6),
                                np.zeros(6))
            times.append((time.perf_counter() - start) / steps * 1e6)
        results.append(statistics.median(times))
    return results[0], results[1]


def bench_inprocess(duration: float, strategy: str = 'load_estimation') -> float:
    """Return the real-time factor of the whole cell's laws in one loop (run_scenario)."""
    from dualarm_control.arm_model import share_dir
    from dualarm_sim.closed_loop import run_scenario, scenario_values

    values = scenario_values(share_dir() / 'scenarios' / 'paper_section4.yaml')
    start = time.perf_counter()
    run_scenario(values, duration=duration, strategy=strategy)
    return duration / (time.perf_counter() - start)


def bench_bag(messages: int, repeats: int) -> tuple[float, float]:
    """Return the median messages per second of writing and of reading a bag."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from dualarm_control.bag import BagWriter, read_messages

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

    from dualarm_control.nodes import cdr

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


class Checkout:
    """A checkout of the project whose scripts the bench runs: this one, or a baseline."""

    def __init__(self, root: Path = ROOT, ref: str | None = None) -> None:
        """``root``: the checkout; ``ref``: the git ref it was made from (None: this one)."""
        self.root, self.ref = root, ref

    @classmethod
    def baseline(cls, ref: str) -> 'Checkout':
        """Return a built worktree of ``ref`` under out/bench-baseline/ (made if missing)."""
        commit = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--verify',
                                 f'{ref}^{{commit}}'], capture_output=True, text=True,
                                check=True).stdout.strip()
        root = ROOT / 'out' / 'bench-baseline' / commit[:12]
        if not (root / 'scripts').is_dir():
            root.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run(['git', '-C', str(ROOT), 'worktree', 'add', '--detach', '--force',
                            str(root), commit], check=True, capture_output=True)
        if not (root / '.venv').exists():
            (root / '.venv').symlink_to(ROOT / '.venv')    # the same pinned packages
        subprocess.run(['bash', str(root / 'scripts' / 'setup.sh')], check=True,
                       capture_output=True)
        return cls(root, f'{ref} ({commit[:12]})')

    def command(self, script: str, *args: str) -> list[str]:
        """Return the command line that runs ``scripts/<script>`` of this checkout."""
        path = self.root / 'scripts' / script
        if self.ref is None:
            return [sys.executable, str(path), *args]
        return ['bash', '-c', f'. {self.root}/scripts/env.sh && exec python "$@"', script,
                str(path), *args]


def run_cell(options: list[str], env: dict[str, str], timeout: float = 600.0,
             checkout: Checkout | None = None) -> dict:
    """Run scripts/run_cell.py with ``options`` (no bag); return its report.json."""
    checkout = checkout or Checkout()
    with tempfile.TemporaryDirectory() as folder:
        result = subprocess.run(
            checkout.command('run_cell.py', '--no-record', '--report', folder, *options),
            env=env, capture_output=True, text=True, timeout=timeout)
        report_path = Path(folder) / 'report.json'
        # a run that went to its end exits by its verdict: 0, 3 (degraded), 4 (stopped)
        if result.returncode not in (0, 3, 4) or not report_path.is_file():
            raise RuntimeError(f'run_cell.py {" ".join(options)} failed (exit '
                               f'{result.returncode}):\n{result.stdout}\n{result.stderr}')
        return json.loads(report_path.read_text())


def _median(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def alternate(options: list[str], repeats: int, env: dict[str, str],
              checkouts: list[Checkout]) -> list[list[dict]]:
    """Return each checkout's reports of ``repeats`` runs, the checkouts taking turns."""
    reports: list[list[dict]] = [[] for _ in checkouts]
    for _ in range(repeats):
        for kept, checkout in zip(reports, checkouts, strict=True):
            kept.append(run_cell(options, env, checkout=checkout))
    return reports


def lockstep_figures(reports: list[dict]) -> dict:
    """Return the median real-time factor of lockstep runs, and each node's peak memory."""
    dt = reports[0]['sim_time_s'] / reports[0]['steps']
    rtf = _median([r['real_time_factor'] for r in reports])
    memory: dict[str, dict[str, list]] = {'rss_mb': {}, 'pss_mb': {}}
    for report in reports:
        for kind, kept in memory.items():
            for name, value in (report.get(f'node_{kind}') or {}).items():
                kept.setdefault(name, []).append(value)
    return {'rtf': rtf, 'steps_per_s': rtf / dt,
            **{kind: {name: max(values) for name, values in kept.items()}
               for kind, kept in memory.items()}}


def realtime_figures(reports: list[dict]) -> dict:
    """Return the median figures of --realtime runs."""
    runs = []
    for report in reports:
        realtime = report['realtime']
        period, steps = realtime['step_period_s'], realtime['steps']
        late = {role: (realtime['late'][role] + realtime['missing'][role]) / steps
                for role in realtime['late']}
        runs.append({
            'rate_hz': realtime['achieved_rate_hz'],
            'period_mean_ms': period['mean'] * 1e3,
            'period_std_ms': period['std'] * 1e3,
            'period_max_ms': period['max'] * 1e3,
            # p50 / p99 of the period and of |period - dt| (None from a plant without them)
            'period_p50_ms': period['p50'] * 1e3 if 'p50' in period else None,
            'period_p99_ms': period['p99'] * 1e3 if 'p99' in period else None,
            'jitter_p50_ms': (period['deviation_p50'] * 1e3 if 'deviation_p50' in period
                              else None),
            'jitter_p99_ms': (period['deviation_p99'] * 1e3 if 'deviation_p99' in period
                              else None),
            'late_fraction': max(late.values()),
            'late_by_arm': late,
            'missing': realtime['missing'],
        })
    result = {key: _median([run[key] for run in runs]) for key in runs[0]
              if key not in ('late_by_arm', 'missing')}
    result['late_by_arm'] = {role: _median([run['late_by_arm'][role] for run in runs])
                             for role in runs[0]['late_by_arm']}
    result['missing'] = runs[len(runs) // 2]['missing']
    return result


RATES = (1000, 500, 250)       # [Hz] the realtime rates of the sweep


def graph_figures(duration: float, repeats: int, env: dict[str, str],
                  checkouts: list[Checkout]) -> list[dict]:
    """Return each checkout's graph figures: lockstep composed and processes, realtime."""
    configurations = [
        ('composed', ['--duration', str(duration), '--composed']),
        ('processes', ['--duration', str(duration)]),
        ('realtime', ['--realtime', '--duration', str(duration)]),
        ('realtime_composed', ['--realtime', '--duration', str(duration), '--composed'])]
    for rate in RATES:
        for mode, extra in (('processes', []), ('composed', ['--composed'])):
            configurations.append((f'realtime_{mode}_{rate}hz', [
                '--realtime', '--rate', str(rate), '--duration', str(duration), *extra]))
    runs = {name: alternate(options, repeats, env, checkouts)
            for name, options in configurations}
    inprocess = [_median([bench_inprocess(duration, 'force_compensation')
                          for _ in range(repeats)])] * len(checkouts)
    figures = []
    for i in range(len(checkouts)):
        kept = _graph_figures(*(runs[name][i] for name, _ in configurations[:4]))
        kept['lockstep_inprocess_force_compensation_rtf'] = inprocess[i]
        for mode in ('composed', 'processes'):
            kept[f'lockstep_{mode}_over_inprocess'] = kept[f'lockstep_{mode}_rtf'] / inprocess[i]
        for name, _ in configurations[4:]:
            sweep = realtime_figures(runs[name][i])
            rate = float(name.split('_')[-1][:-2])
            kept[name] = {'rate_over_target': sweep['rate_hz'] / rate,
                          'late_fraction': sweep['late_fraction']}
        figures.append(kept)
    return figures


def _graph_figures(composed, processes, realtime, realtime_composed) -> dict:
    composed, processes = lockstep_figures(composed), lockstep_figures(processes)
    realtime = realtime_figures(realtime)
    realtime_composed = realtime_figures(realtime_composed)
    figures = {
        'lockstep_composed_rtf': composed['rtf'],
        'lockstep_composed_steps_per_s': composed['steps_per_s'],
        'lockstep_processes_rtf': processes['rtf'],
        'lockstep_processes_steps_per_s': processes['steps_per_s'],
        'realtime_rate_hz': realtime['rate_hz'],
        'realtime_period_p50_ms': realtime['period_p50_ms'],
        'realtime_period_p99_ms': realtime['period_p99_ms'],
        'realtime_period_std_ms': realtime['period_std_ms'],
        'realtime_period_max_ms': realtime['period_max_ms'],
        'realtime_jitter_p50_ms': realtime['jitter_p50_ms'],
        'realtime_jitter_p99_ms': realtime['jitter_p99_ms'],
        'realtime_late_fraction': realtime['late_fraction'],
        'realtime_late_by_arm': realtime['late_by_arm'],
        'realtime_missing_steps': realtime['missing'],
        'realtime_composed_rate_hz': realtime_composed['rate_hz'],
        'realtime_composed_period_p99_ms': realtime_composed['period_p99_ms'],
        'realtime_composed_jitter_p50_ms': realtime_composed['jitter_p50_ms'],
        'realtime_composed_jitter_p99_ms': realtime_composed['jitter_p99_ms'],
        'realtime_composed_late_fraction': realtime_composed['late_fraction'],
        'node_rss_mb': processes['rss_mb'],
        'node_pss_mb': processes['pss_mb'],
        'composed_rss_mb': composed['rss_mb'].get('composed'),
    }
    return figures


def core_figures(quick: bool, repeats: int) -> dict:
    """Return the core's figures, measured in this process."""
    steps = 2000 if quick else 10_000
    figures = {'plant_steps_per_s': bench_plant(steps, repeats)}
    figures['plant_real_time_factor_at_1ms'] = figures['plant_steps_per_s'] * 1e-3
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


def _format(value) -> str:
    if value is None:
        return f'{"-":>14}'
    if isinstance(value, str):
        return f'{value:>14}'
    if isinstance(value, dict):
        return '  ' + ', '.join(f'{k} {_format(v).strip()}' for k, v in value.items())
    return f'{value:>14,.{3 if abs(value) < 10 else 1}f}'


HIGHER_IS_FASTER = ('_rtf', '_steps_per_s', '_rate_hz', '_msgs_per_s')
LOWER_IS_FASTER = ('_us', 'estimator_batch_1e6_s', 'estimator_batch_1e6_one_blas_thread_s')


def speedups(current: dict, baseline: dict) -> dict:
    """Return current over baseline for the rates, baseline over current for the times."""
    result = {}
    for key, value in current.items():
        old = baseline.get(key)
        if not isinstance(value, (int, float)) or not isinstance(old, (int, float)):
            continue
        if key.endswith(HIGHER_IS_FASTER) and old > 0:
            result[key] = value / old
        elif key.endswith(LOWER_IS_FASTER) and value > 0:
            result[key] = old / value
    return result


def baseline_core(checkout: Checkout, quick: bool, repeats: int | None) -> dict:
    """Return the core figures of the baseline, by its own bench.py.

    An older bench.py measures only the core and takes fewer options: only those its
    --help names are passed.
    """
    known = subprocess.run(checkout.command('bench.py', '--help'), check=True,
                           capture_output=True, text=True, timeout=300).stdout
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / 'bench.json'
        args = ['--json', str(path)] + (['--quick'] if quick else [])
        if '--only' in known:
            args += ['--only', 'core']
        if repeats and '--repeats' in known:
            args += ['--repeats', str(repeats)]
        subprocess.run(checkout.command('bench.py', *args), check=True, capture_output=True,
                       text=True, timeout=1800)
        figures = json.loads(path.read_text())
    figures.pop('bench_wall_s', None)
    return figures


def main() -> None:
    """Run the benchmarks, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer, shorter repeats '
                        '(under 2 minutes without --baseline)')
    parser.add_argument('--json', type=Path, default=Path('out/bench.json'),
                        help='where to write the figures (default: out/bench.json)')
    parser.add_argument('--only', default=','.join(GROUPS),
                        help=f'comma-separated groups to run, of {GROUPS} (default: all)')
    parser.add_argument('--repeats', type=int, default=None,
                        help='repeats of each figure (default: 3 quick, else 7; the graph '
                             'runs 1 quick, else 3)')
    parser.add_argument('--graph-duration', type=float, default=None,
                        help='simulated seconds of each graph run (default 1 quick, else 2)')
    parser.add_argument('--env', action='append', default=[], metavar='KEY=VALUE',
                        help="an environment variable for the graph's processes")
    parser.add_argument('--baseline', metavar='GIT_REF', default=None,
                        help='also measure this commit, in the same run (e.g. the one before '
                             'a change), and print the speed-ups')
    args = parser.parse_args()
    groups = [g for g in args.only.split(',') if g]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        parser.error(f'unknown groups {unknown}; known: {GROUPS}')
    env = dict(os.environ)
    for item in args.env:
        key, _, value = item.partition('=')
        if not key or not _:
            parser.error(f'--env takes KEY=VALUE, got {item!r}')
        env[key] = value
    checkouts = [Checkout()]
    if args.baseline is not None:
        try:
            checkouts.append(Checkout.baseline(args.baseline))
        except subprocess.CalledProcessError as error:
            parser.error(f'cannot check out and build --baseline {args.baseline}: '
                         f'{error.stderr or error}')
    figures: dict = {}
    old: dict = {}
    start = time.monotonic()
    if 'core' in groups:
        figures.update(core_figures(args.quick, args.repeats or (3 if args.quick else 7)))
        if len(checkouts) > 1:
            old.update(baseline_core(checkouts[1], args.quick, args.repeats))
    if 'graph' in groups:
        graph = graph_figures(args.graph_duration or (1.0 if args.quick else 2.0),
                              args.repeats or (1 if args.quick else 3), env, checkouts)
        figures.update(graph[0])
        if len(checkouts) > 1:
            old.update(graph[1])
        figures['graph_environment'] = {item.partition('=')[0]: item.partition('=')[2]
                                        for item in args.env}
    if len(checkouts) > 1:
        figures['baseline'] = {'ref': checkouts[1].ref, 'figures': old}
        figures['speedup'] = speedups(figures, old)
    figures['bench_wall_s'] = time.monotonic() - start
    _print(figures, old, figures.get('speedup', {}))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + '\n')
    print(f'written: {args.json}')


def _print(figures: dict, old: dict, speedup: dict) -> None:
    header = f'{"figure":<34}{"value":>14}'
    if old:
        header += f'{"baseline":>14}{"speed-up":>10}'
    print(header)
    for name, value in figures.items():
        if name in ('baseline', 'speedup'):
            continue
        line = f'{name:<34}{_format(value)}'
        if old and not isinstance(value, dict):
            line += _format(old.get(name))
            line += f'{speedup[name]:>9.2f}x' if name in speedup else ''
        print(line)
        if old and isinstance(value, dict) and isinstance(old.get(name), dict):
            print(f'{"  baseline":<34}{_format(old[name])}')
    if old:
        print(f'baseline: {figures["baseline"]["ref"]}')


if __name__ == '__main__':
    main()
