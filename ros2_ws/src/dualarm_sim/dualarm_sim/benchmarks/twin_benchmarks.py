"""What a control step of the cell's laws costs: the twin's CPU per step, checkout by checkout.

``twin_cpu_per_step_ms``: by scenario (paper_section4, lift_and_carry, each with its own
strategy and duration), the process CPU time one 4 ms control step of every node's law
takes in the twin (closed_loop.run_scenario in lockstep: the laws with no ROS), over the
whole run but its first 20 steps, the median of repeats. Each checkout measures it with its
own code in a fresh process, the checkouts taking turns, so that a baseline's figure
(``bench.py --baseline REF``) comes from the same minutes of the machine.
"""

import json
import statistics
import subprocess

from dualarm_sim.benchmarks.baseline_checkout import Checkout

SCENARIOS = ('paper_section4', 'lift_and_carry')
PERIOD = 0.004          # [s] the five processes' realtime default (250 Hz)
WARMUP = 20             # steps not counted

# runs in every checkout measured, the baseline's too: it names only what all of them have
# (the scenarios beside the dualarm_control package, run_scenario and scenario_values)
MEASURE = f"""
import json, sys, time
from pathlib import Path
import dualarm_control
from dualarm_sim.closed_loop import run_scenario, scenario_values
marks = []
scenarios = Path(dualarm_control.__file__).resolve().parents[1] / 'scenarios'
values = scenario_values(scenarios / (sys.argv[1] + '.yaml'))
run_scenario(values, control_period={PERIOD},
             on_step=lambda record: marks.append(time.process_time()))
counted = marks[{WARMUP}:]
print(json.dumps((counted[-1] - counted[0]) / (len(counted) - 1) * 1e3))
"""


def twin_figures(repeats: int, checkouts: list[Checkout]) -> list[dict]:
    """Return each checkout's ``twin_cpu_per_step_ms`` (by scenario), measured in turns."""
    times: list[dict[str, list[float]]] = [{name: [] for name in SCENARIOS} for _ in checkouts]
    for _ in range(repeats):
        for name in SCENARIOS:
            for kept, checkout in zip(times, checkouts, strict=True):
                result = subprocess.run(checkout.python(MEASURE, name), capture_output=True,
                                        text=True, timeout=600, check=True)
                kept[name].append(json.loads(result.stdout.strip().splitlines()[-1]))
    return [{'twin_cpu_per_step_ms': {name: statistics.median(values)
                                      for name, values in kept.items()}}
            for kept in times]
