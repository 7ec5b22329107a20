"""Where the cell's installed files are: executables, share folders and scenario files."""

from __future__ import annotations

import os
from pathlib import Path

INSTALL = Path(os.environ.get('DUALARM_ROOT', Path(__file__).resolve().parents[5])) \
    / 'ros2_ws' / 'install'


def share(package: str, *parts: str) -> Path:
    """Return a file of an installed package's share folder."""
    return INSTALL.joinpath(package, 'share', package, *parts)


def executable(package: str, name: str) -> Path:
    """Return an installed executable of a package (what `ros2 run package name` runs)."""
    return INSTALL / package / 'lib' / package / name


def scenario_path(name: str) -> Path:
    """Return a scenario file from a name (scenarios/<name>.yaml) or a path."""
    path = Path(name)
    if path.suffix in ('.yaml', '.yml'):
        if not path.is_file():
            raise FileNotFoundError(f'scenario file not found: {path}')
        return path
    candidate = share('dualarm_control', 'scenarios', f'{name}.yaml')
    if not candidate.is_file():
        known = sorted(p.stem for p in share('dualarm_control', 'scenarios').glob('*.yaml'))
        raise FileNotFoundError(f'unknown scenario {name!r}; known: {known}')
    return candidate
