"""The checkouts whose scripts the bench runs: the project's own, or a git worktree of a ref.

``--baseline GIT_REF`` of scripts/bench.py measures the same figures of another commit
(e.g. the one before a change) in the same run: it is checked out into
out/bench-baseline/<commit> (a git worktree on the project's venv, built once by its
scripts/setup.sh), its core figures are its own bench.py's (:func:`baseline_core`), and
its graph runs alternate with the project's (baseline, current, baseline, ...), so both see
the same machine load.
"""

import json
from pathlib import Path
import subprocess
import sys
import tempfile


class Checkout:
    """A checkout of the project whose scripts the bench runs: this one, or a baseline."""

    def __init__(self, root: Path, ref: str | None = None) -> None:
        """``root``: the checkout; ``ref``: the git ref it was made from (None: this one)."""
        self.root, self.ref = root, ref

    @classmethod
    def baseline(cls, ref: str, project: Path) -> 'Checkout':
        """Return a built worktree of ``project``'s ``ref`` under its out/bench-baseline/.

        Made if missing. ``project``: the checkout the bench runs from (its git repository,
        its venv).
        """
        commit = subprocess.run(['git', '-C', str(project), 'rev-parse', '--verify',
                                 f'{ref}^{{commit}}'], capture_output=True, text=True,
                                check=True).stdout.strip()
        root = project / 'out' / 'bench-baseline' / commit[:12]
        if not (root / 'scripts').is_dir():
            root.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run(['git', '-C', str(project), 'worktree', 'add', '--detach',
                            '--force', str(root), commit], check=True, capture_output=True)
        if not (root / '.venv').exists():
            (root / '.venv').symlink_to(project / '.venv')    # the same pinned packages
        subprocess.run(['bash', str(root / 'scripts' / 'setup.sh')], check=True,
                       capture_output=True)
        return cls(root, f'{ref} ({commit[:12]})')

    def python(self, code: str, *args: str) -> list[str]:
        """Return the command line that runs ``code`` (python -c) with this checkout's code."""
        if self.ref is None:
            return [sys.executable, '-c', code, *args]
        return ['bash', '-c', f'. {self.root}/scripts/env.sh && exec python -c "$@"', 'python',
                code, *args]

    def command(self, script: str, *args: str) -> list[str]:
        """Return the command line that runs ``scripts/<script>`` of this checkout."""
        path = self.root / 'scripts' / script
        if self.ref is None:
            return [sys.executable, str(path), *args]
        return ['bash', '-c', f'. {self.root}/scripts/env.sh && exec python "$@"', script,
                str(path), *args]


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
