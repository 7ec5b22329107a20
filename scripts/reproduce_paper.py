#!/usr/bin/env python3
"""Reproduce the seed paper's Section 4 (Figs. 8, 10, 11) as written, and say what it shows.

    python scripts/reproduce_paper.py --out out/paper

Writes fig8.png (a-f: end-effector position, velocity, acceleration, joint positions,
velocities, B1), fig10.png (a-d: F1, F2, internal force, T1 before compensation),
fig11.png (a-d: the same after compensation) and summary.json. The computation and every
choice the paper leaves open (units of Eq. 48, delt, kp, the error model) are in
dualarm_control/paper_section4.py.

As printed, the 8 kg load asks joint 6 for far less than 3 N m, so nothing saturates and
the compensation never starts. To show what Eqs. 25-46 then do, the run is repeated with
joint 6's limit scaled to 60 % of its peak torque (``--scaled-fraction``); fig11.png and
summary.json's ``scaled_limit`` block come from that run.
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dualarm_control.paper_section4 import compute, summary  # noqa: E402

JOINTS = [f'joint {j}' for j in range(1, 7)]
AXES6 = ['x', 'y', 'z', 'rx', 'ry', 'rz']


def _panel(ax, t, values, labels, title, unit, limits=None):
    for column, label in zip(np.atleast_2d(values.T), labels, strict=True):
        ax.plot(t, column, label=label, linewidth=1.2)
    if limits is not None:
        ax.axhline(limits, color='k', linestyle='--', linewidth=0.8, label='limit joint 6')
        ax.axhline(-limits, color='k', linestyle='--', linewidth=0.8)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel('time [s]')
    ax.set_ylabel(unit)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=3)


def figure8(result, path):
    """Fig. 8 (a-f): the leader's motion and its dynamics B1."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 10))
    t = result.time
    _panel(axes[0, 0], t, result.x, ['x', 'y', 'z'], '(a) end-effector position', 'm')
    _panel(axes[0, 1], t, result.xd, AXES6, '(b) end-effector velocity', 'm/s, rad/s')
    _panel(axes[1, 0], t, result.xdd, AXES6, '(c) end-effector acceleration',
           'm/s^2, rad/s^2')
    _panel(axes[1, 1], t, np.rad2deg(result.q), JOINTS, '(d) joint positions', 'deg')
    _panel(axes[2, 0], t, result.qd, JOINTS, '(e) joint velocities', 'rad/s')
    _panel(axes[2, 1], t, result.b1, JOINTS, '(f) leader dynamics B1 (Newton-Euler)', 'N m')
    fig.suptitle('Fig. 8: leader motion along Eqs. 47-50 (gravity neglected)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_forces(result, path, after: bool, title: str):
    """Fig. 10 (before) or Fig. 11 (after compensation) (a-d)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    t = result.time
    f1 = result.f1_after if after else result.f1
    f2 = result.f2_after if after else result.f2
    internal = result.internal_after if after else result.internal
    torque = result.t1_after_required if after else result.t1
    _panel(axes[0, 0], t, f1, AXES6, '(a) leader end-effector force F1', 'N, N m')
    _panel(axes[0, 1], t, f2, AXES6, '(b) follower end-effector force F2', 'N, N m')
    _panel(axes[1, 0], t, internal, AXES6, '(c) internal force (F1 - F2) / 2', 'N, N m')
    _panel(axes[1, 1], t, torque, JOINTS, '(d) leader joint torque T1', 'N m',
           limits=result.limits[5])
    if after:
        on = result.active.astype(float)
        axes[1, 1].fill_between(t, 0, 1, where=on > 0, color='orange', alpha=0.15,
                                transform=axes[1, 1].get_xaxis_transform(),
                                label='compensation active')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Compute both runs, write the figures and summary.json, print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('out/paper'),
                        help='output folder (default: out/paper)')
    parser.add_argument('--scaled-fraction', type=float, default=0.6,
                        help="joint 6's limit in the second run, as a fraction of its peak")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    printed = compute()
    figures = summary(printed)
    peak = figures['joint6_torque_max_before_Nm']
    scaled = compute(joint6_limit=args.scaled_fraction * peak)
    figures['scaled_limit'] = {'joint6_limit_Nm': args.scaled_fraction * peak,
                               **summary(scaled)}
    figures['joint6_saturates_as_printed'] = bool(peak > 3.0)
    figure8(printed, args.out / 'fig8.png')
    figure_forces(printed, args.out / 'fig10.png', after=False,
                  title='Fig. 10: before compensation (8 kg, joint 6 limit 3 N m, as printed)')
    figure_forces(scaled, args.out / 'fig11.png', after=True,
                  title=f'Fig. 11: after compensation (joint 6 limit scaled to '
                        f'{args.scaled_fraction * peak:.3f} N m, Eqs. 25-46 as printed)')
    (args.out / 'summary.json').write_text(json.dumps(figures, indent=2) + '\n')
    for key, value in figures.items():
        if isinstance(value, dict):
            for inner, number in value.items():
                print(f'  scaled_limit.{inner:<34} {number:.6g}')
        else:
            print(f'  {key:<47} {value:.6g}' if not isinstance(value, bool)
                  else f'  {key:<47} {value}')
    print(f'written: {args.out}/fig8.png fig10.png fig11.png summary.json')


if __name__ == '__main__':
    main()
