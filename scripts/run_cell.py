#!/usr/bin/env python3
"""Run the simulated cell: every node as its own process, one scenario, a report.

    python scripts/run_cell.py [--scenario paper_section4] [--strategy force_compensation]
                               [--duration S] [--report DIR] [--domain-id N] [--composed]
                               [--namespace /NS]
                               [--bag PATH [--overwrite] | --no-record] [--realtime]
                               [--rate HZ]
                               [--live [PORT]] [-p NODE.NAME:=VALUE ...]

Starts plant_simulator, leader_position_controller, follower_force_controller,
compensation_supervisor and load_estimator from their installed executables (as `ros2 run`
would), on a private ROS_DOMAIN_ID with localhost discovery, once every section and key of
the scenario (and of each -p) is one its node declares, of its type and range
(dualarm_sim/scenario_check.py: a misspelled name is refused with the closest known
one); waits until every node is
heard, runs the scenario to its end in lockstep (or, with --realtime, on the plant's
wall-clock timer), stops the graph with SIGINT and checks every exit code.
Records every topic to the bag folder DIR/run (rosbag2's layout: run_0.mcap, MCAP in the
ros2 profile, and metadata.yaml)
unless --no-record. Writes DIR/report.json, DIR/run.png and each node's log. Prints the
run's verdict and exits with its code (dualarm_control/verdict.py): 0 within_bounds (eps
within delta, 10 % tolerance, no drive at its torque limit), 3 degraded (it left those
bounds: by how much and how long), 4 protective_stop (the plant stopped the arms: why and
when), 1 failed (a node died, a timeout, an exit code not 0); 130 when Ctrl-C (SIGINT),
SIGTERM or SIGHUP stopped it, after every node it started is gone.
With --live [PORT], a Foxglove bridge (live_view) serves every topic while the cell runs,
on ws://127.0.0.1:PORT (8765 by default).
"""

import argparse
from pathlib import Path
import sys

from dualarm_control.supervisor import STRATEGIES
from dualarm_sim.bringup.live_view import DEFAULT_PORT
from dualarm_sim.bringup.starter.run_command import run_command


def main() -> int:
    """Parse the options; run the cell (starter.run_command); return its exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='paper_section4',
                        help='scenario name (scenarios/NAME.yaml) or a YAML path')
    parser.add_argument('--strategy', default=None, choices=STRATEGIES,
                        help="the supervisor's (default: the scenario's, else "
                             'force_compensation')
    parser.add_argument('-p', '--param', action='append', default=[],
                        metavar='NODE.NAME:=VALUE',
                        help='set one parameter of one node over the scenario, as ros2 -p '
                             '(the value read as YAML: 3.0 is a float, 3 an integer); '
                             'repeatable')
    parser.add_argument('--duration', type=float, default=None,
                        help="simulated seconds (default: the scenario's)")
    parser.add_argument('--report', type=Path, default=Path('out/run'),
                        help='folder for report.json, run.png, logs (default: out/run)')
    parser.add_argument('--bag', type=Path, default=None,
                        help='record every topic to this bag folder, as rosbag2 writes one '
                             '(BAG/BAG_0.mcap and metadata.yaml; default: DIR/run)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace a --bag folder that exists (refused otherwise; the '
                             'default DIR/run is replaced run after run)')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--allow-others', action='store_true',
                        help="start even when nodes it did not start publish the cell's "
                             'topics on its domain and namespace (refused otherwise; the '
                             'nodes still refuse a topic with two publishers)')
    parser.add_argument('--composed', action='store_true',
                        help='every node in this one process, on one executor')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: a free private one, 100-199)')
    parser.add_argument('--namespace', default='/', metavar='/NS',
                        help="the cell's namespace: every node, topic and service under it "
                             "(as -r __ns:=/NS would), so that cells on one --domain-id do not "
                             "meet (default: /)")
    parser.add_argument('--realtime', action='store_true',
                        help='the plant steps on a wall-clock timer with whatever commands '
                             'came (clock_mode realtime); nobody waits in lockstep')
    parser.add_argument('--rate', type=float, default=None,
                        help="the exchange rate [Hz]: control_period = 1 / rate on every "
                             "node (default: the scenario's, 1000 Hz; --realtime: 250 Hz "
                             "five processes, 1000 Hz composed, lowered to one this machine "
                             "keeps)")
    parser.add_argument('--keep-rate', action='store_true',
                        help='--realtime: run at --rate even when the step timed before the '
                             'start says this machine will not keep it (refused otherwise)')
    parser.add_argument('--live', type=int, nargs='?', const=DEFAULT_PORT, default=None,
                        metavar='PORT',
                        help='serve every topic to Foxglove while the cell runs, on '
                             f'ws://127.0.0.1:PORT (default {DEFAULT_PORT})')
    args = parser.parse_args()
    if args.live is not None and not 0 < args.live < 65536:
        parser.error(f'--live takes a TCP port, 1-65535, got {args.live}')
    if args.rate is not None and not args.rate > 0:
        parser.error(f'--rate must be > 0 Hz, got {args.rate:g}')
    return run_command(args)


if __name__ == '__main__':
    sys.exit(main())
