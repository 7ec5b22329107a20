"""The run's plots: run.png with the leader's torque and error, the forces and the estimate."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dualarm_sim.bringup.starter.monitor import Monitor, message_stamp, topic_series


def plot_run(monitor: Monitor, folder: Path, steps: int, heading: str) -> None:
    """Plot the run to run.png in ``folder`` (nothing when no step was answered)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    tracking = topic_series(monitor, '/leader/tracking', steps)
    if not tracking:
        return
    t = np.array([message_stamp(m) for m in tracking]) * 1e-9
    required = np.array([m.torque_required for m in tracking])
    limits = np.array(tracking[0].torque_limit)
    fig, axes = plt.subplots(3, 2, figsize=(12, 11))
    for j in range(required.shape[1]):
        axes[0, 0].plot(t, required[:, j] / limits[j], label=f'joint {j + 1}')
    axes[0, 0].axhline(1.0, color='k', linestyle='--', linewidth=0.8)
    axes[0, 0].axhline(-1.0, color='k', linestyle='--', linewidth=0.8)
    axes[0, 0].set(title='leader torque required / limit', xlabel='time [s]', ylabel='[1]')
    axes[0, 0].legend(fontsize=7, ncol=3)
    eps = np.array([m.position_error_norm for m in tracking])
    axes[0, 1].plot(t, eps * 1e3, label='eps')
    axes[0, 1].axhline(tracking[0].position_error_bound * 1e3, color='k', linestyle='--',
                       label='delta')
    axes[0, 1].set(title='leader position error (Eq. 24)', xlabel='time [s]', ylabel='mm')
    axes[0, 1].legend(fontsize=7)
    for ax, topic, title in ((axes[1, 0], '/leader/wrench', 'leader sensor force'),
                             (axes[1, 1], '/follower/compensation_wrench',
                              'compensating wrench (force, world)')):
        series = topic_series(monitor, topic, steps)
        if series:
            ts = np.array([message_stamp(m) for m in series]) * 1e-9
            force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                              for m in series])
            for k, axis in enumerate('xyz'):
                ax.plot(ts, force[:, k], label=f'f{axis}')
        ax.set(title=title, xlabel='time [s]', ylabel='N')
        ax.legend(fontsize=7)
    follower = topic_series(monitor, '/follower/wrench', steps)
    if follower:
        ts = np.array([message_stamp(m) for m in follower]) * 1e-9
        force = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                          for m in follower])
        for k, axis in enumerate('xyz'):
            axes[1, 0].plot(ts, force[:, k], linestyle=':', label=f'follower f{axis}')
        axes[1, 0].set_title('sensor forces: leader (solid), follower (dotted)')
        axes[1, 0].legend(fontsize=6, ncol=2)
    _plot_estimate(monitor, axes[2])
    _mark_events(monitor, steps, axes.ravel())
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(heading)
    fig.tight_layout()
    fig.savefig(folder / 'run.png', dpi=100)
    plt.close(fig)


def _mark_events(monitor: Monitor, steps: int, axes) -> None:
    """Shade where compensation was active; a line where the estimate first converged."""
    status = topic_series(monitor, '/compensation/status', steps)
    spans, start = [], None
    for message in status:
        t = message_stamp(message) * 1e-9
        if message.compensation_active and start is None:
            start = t
        elif not message.compensation_active and start is not None:
            spans.append((start, t))
            start = None
    if start is not None:
        spans.append((start, message_stamp(status[-1]) * 1e-9))
    converged = next((message_stamp(m) * 1e-9 for m in monitor.estimates if m.status == 1), None)
    for ax in axes:
        for index, (begin, end) in enumerate(spans):
            ax.axvspan(begin, end, color='tab:orange', alpha=0.12,
                       label='compensation active' if index == 0 else None)
        if converged is not None:
            ax.axvline(converged, color='tab:green', linestyle='-.', linewidth=1.0,
                       label='estimate converged')
    if spans or converged is not None:
        axes[1].legend(fontsize=7)


def _plot_estimate(monitor: Monitor, axes) -> None:
    """Mass and centre of mass of the estimate with +-1 std bands, against the truth."""
    from dualarm_control.estimation.uncertainty import standard_deviations

    estimates = [m for m in monitor.estimates if m.sample_count > 0 and m.mass > 0]
    truth = monitor.truth[-1] if monitor.truth else None
    axes[0].set(title='load mass estimate +- 1 std', xlabel='time [s]', ylabel='kg')
    axes[1].set(title='centre of mass estimate +- 1 std (follower sensor frame)',
                xlabel='time [s]', ylabel='m')
    if not estimates:
        return
    t = np.array([message_stamp(m) for m in estimates]) * 1e-9
    std = np.array([standard_deviations(np.reshape(m.parameter_covariance, (10, 10)))
                    for m in estimates])
    mass = np.array([m.mass for m in estimates])
    axes[0].plot(t, mass, label='estimate')
    axes[0].fill_between(t, mass - std[:, 0], mass + std[:, 0], alpha=0.3)
    com = np.array([[m.center_of_mass.x, m.center_of_mass.y, m.center_of_mass.z]
                    for m in estimates])
    for k, axis in enumerate('xyz'):
        spread = std[:, 1 + k] / mass
        axes[1].plot(t, com[:, k], label=f'c{axis}')
        axes[1].fill_between(t, com[:, k] - spread, com[:, k] + spread, alpha=0.3)
    if truth is not None:
        axes[0].axhline(truth.mass, color='k', linestyle='--', label='true')
        for value in (truth.center_of_mass.x, truth.center_of_mass.y, truth.center_of_mass.z):
            axes[1].axhline(value, color='k', linestyle='--', linewidth=0.8)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
