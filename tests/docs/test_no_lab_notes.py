"""The documents and the code say what is, not when or at which commit it was measured.

docs/*.md, README.md and every tracked .py file under ros2_ws/src, scripts and tests must not
name a commit (a word of 7-40 lowercase hex digits, with a digit and a letter, that is a
prefix of a commit of this repository: ``git rev-list --all`` decides, so colour codes,
digests or hex test data do not count) nor a date of the form 20YY-MM-DD. History goes to
CHANGELOG.md, which may name anything. A word that must stay is listed in EXCEPTIONS with
its reason; an exception no longer needed fails too, so the list stays true.
"""

from bisect import bisect_left
from pathlib import Path
import re
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[2]
THIS = Path(__file__).resolve().relative_to(ROOT).as_posix()

_HEX_WORD = re.compile(r'(?<![0-9A-Za-z_])[0-9a-f]{7,40}(?![0-9A-Za-z_])')
_DATE = re.compile(r'(?<![0-9A-Za-z_])20\d\d-(?:0[1-9]|1[0-2])-(?:0[1-9]|[12]\d|3[01])'
                   r'(?![0-9A-Za-z_])')

# (path, word) -> why the word stays. This file is not scanned: it names what it allows.
EXCEPTIONS: dict[tuple[str, str], str] = {}


def _git(*args: str) -> list[str]:
    return subprocess.run(['git', *args], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.split()


@pytest.fixture(scope='module')
def commits() -> list[str]:
    if not (ROOT / '.git').exists():
        pytest.skip('not a git checkout: no commits to compare against')
    return sorted(_git('rev-list', '--all'))


def scanned_files() -> list[str]:
    """Return the repository paths this test reads, sorted."""
    paths = _git('ls-files', '--', 'README.md', 'docs', 'ros2_ws/src', 'scripts', 'tests')
    return sorted(
        path for path in paths
        if path != THIS and (
            path == 'README.md'
            or (path.startswith('docs/') and path.count('/') == 1 and path.endswith('.md'))
            or (not path.startswith('docs/') and path.endswith('.py'))))


def is_commit(word: str, commits: list[str]) -> bool:
    """Return whether ``word`` looks like a commit hash and abbreviates one of ``commits``."""
    if not (re.search(r'\d', word) and re.search(r'[a-f]', word)):
        return False
    i = bisect_left(commits, word)
    return i < len(commits) and commits[i].startswith(word)


def lab_notes(text: str, commits: list[str]) -> list[tuple[int, str]]:
    """Return (line number, word) of every commit hash and date in ``text``."""
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        found += [(number, w) for w in _HEX_WORD.findall(line) if is_commit(w, commits)]
        found += [(number, w) for w in _DATE.findall(line)]
    return found


@pytest.fixture(scope='module')
def findings(commits) -> dict[tuple[str, str], list[int]]:
    result: dict[tuple[str, str], list[int]] = {}
    for path in scanned_files():
        file = ROOT / path
        if not file.is_file():              # deleted in the work tree
            continue
        for number, word in lab_notes(file.read_text(encoding='utf-8'), commits):
            result.setdefault((path, word), []).append(number)
    return result


def test_no_commit_hash_or_date_outside_the_changelog(findings):
    unexplained = [f'{path}:{",".join(map(str, lines))}: {word}'
                   for (path, word), lines in sorted(findings.items())
                   if (path, word) not in EXCEPTIONS]
    assert not unexplained, (
        'say what is measured and how to reproduce it (bench.py --baseline REF), not the '
        'commit or the day; history goes to CHANGELOG.md:\n' + '\n'.join(unexplained))


def test_every_exception_is_still_needed(findings):
    stale = [f'{path}: {word}' for path, word in EXCEPTIONS if (path, word) not in findings]
    assert not stale, f'remove these from EXCEPTIONS, the word is gone: {stale}'


def test_the_detector_finds_hashes_and_dates_and_nothing_else():
    commits = sorted(['0123abcd' + 'e' * 32, 'f' * 40])
    date = '20' + '31-02-14'
    text = (f'at 0123abc and 0123abcde, {date}\n'
            'not: deadbeef 0123abc_x 1234567 abcdefa 0123abd 9681368e 2031-13-01 #ff00aa')
    assert lab_notes(text, commits) == [(1, '0123abc'), (1, '0123abcde'), (1, date)]
