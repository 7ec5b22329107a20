"""The stored Fourier excitation: a design's parameters, read from and written to its file.

The design is computed offline (``scripts/design_excitation.py``, with
:mod:`dualarm_control.excitation.optimiser`) and stored as data
(``config/fourier_excitation.yaml``, :func:`load_design`); nodes only read it, as a path
(``trajectory.FourierTrajectory.from_design``). It is data: this module imports no
trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from dualarm_control.arm_description import share_dir

DESIGN_FILE = 'fourier_excitation.yaml'


def design_path() -> Path:
    """Return the installed (or source) path of the stored design."""
    return share_dir() / 'config' / DESIGN_FILE


@dataclass(frozen=True)
class Design:
    """A stored Fourier excitation: the trajectory's parameters and what it was made for."""

    q0: tuple[float, ...]                     # [rad]
    base_frequency: float                     # f_f [Hz]
    sine: tuple[tuple[float, ...], ...]       # (n, K) a_jk [rad]
    cosine: tuple[tuple[float, ...], ...]     # (n, K) b_jk [rad]


def load_design(path: str | Path | None = None) -> Design:
    """Read a design file (default: the package's)."""
    data = yaml.safe_load(Path(path or design_path()).read_text())
    return Design(tuple(map(float, data['q0'])), float(data['base_frequency']),
                  tuple(tuple(map(float, row)) for row in data['sine']),
                  tuple(tuple(map(float, row)) for row in data['cosine']))


def save_design(design: Design, path: str | Path, comment: str = '') -> None:
    """Write a design file; ``comment`` lines go first (what made it)."""
    header = ''.join(f'# {line}\n' for line in comment.splitlines())
    body = yaml.safe_dump({'q0': [float(v) for v in design.q0],
                           'base_frequency': float(design.base_frequency),
                           'sine': [[float(v) for v in row] for row in design.sine],
                           'cosine': [[float(v) for v in row] for row in design.cosine]},
                          default_flow_style=None, sort_keys=False, width=99)
    Path(path).write_text(header + body)
