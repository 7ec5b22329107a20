"""The README stays short and every relative link of README.md and docs/*.md resolves.

A link points to a file of the repository, and a ``#anchor`` to a heading of that file by
GitHub's slug rules (lower case; punctuation but ``-`` and ``_`` dropped; spaces to ``-``; a
repeated heading gets ``-1``, ``-2``). Links and headings inside code are not links.
"""

from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[2]
README_MAX_LINES = 200
DOCUMENTS = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]

_FENCE = re.compile(r'^(```|~~~).*?^\1[^\n]*$', re.MULTILINE | re.DOTALL)
_INLINE_CODE = re.compile(r'`[^`\n]*`')
_LINK = re.compile(r'!?\[[^\[\]]*\]\(\s*<?([^()\s>]+)>?(?:\s+"[^"]*")?\s*\)')
_HEADING = re.compile(r'^#{1,6}\s+(.+?)\s*#*\s*$', re.MULTILINE)


def _prose(text: str) -> str:
    """Return the text without fenced code blocks."""
    return _FENCE.sub('', text)


def slug(heading: str) -> str:
    """Return GitHub's anchor for a heading's text (before de-duplication)."""
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', heading)   # a link's text only
    text = text.strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(text: str) -> set[str]:
    """Return every heading's anchor of a markdown text, de-duplicated as GitHub does."""
    seen: dict[str, int] = {}
    result = set()
    for match in _HEADING.finditer(_prose(text)):
        base = slug(match.group(1))
        count = seen.get(base, 0)
        seen[base] = count + 1
        result.add(base if count == 0 else f'{base}-{count}')
    return result


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """Return each relative link of a markdown file that points nowhere, with the reason."""
    text = _INLINE_CODE.sub('', _prose(path.read_text(encoding='utf-8')))
    problems = []
    for target in _LINK.findall(text):
        if re.match(r'^[a-z][a-z0-9+.-]*:', target):   # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition('#')
        destination = (path.parent / file_part).resolve() if file_part else path
        if not destination.exists():
            problems.append(f'{target}: no file {destination}')
            continue
        try:
            destination.relative_to(root)
        except ValueError:
            problems.append(f'{target}: outside the repository')
            continue
        if anchor and destination.suffix == '.md' and \
                anchor not in anchors(destination.read_text(encoding='utf-8')):
            problems.append(f'{target}: no heading #{anchor} in {destination.name}')
    return problems


def test_the_readme_is_at_most_200_lines():
    lines = (ROOT / 'README.md').read_text(encoding='utf-8').splitlines()
    assert len(lines) <= README_MAX_LINES, f'README.md has {len(lines)} lines'


@pytest.mark.parametrize('document', DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(document):
    assert broken_links(document) == []


def test_the_readme_links_every_docs_page():
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    unlinked = [p.name for p in DOCUMENTS[1:] if f'docs/{p.name}' not in text]
    assert unlinked == []


def test_the_checker_finds_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / 'other.md').write_text('# A page\n\n## Strategy 1 in the loop: `--strategy x`\n'
                                       '## Twice\n## Twice\n')
    page = tmp_path / 'page.md'
    page.write_text('[ok](other.md#strategy-1-in-the-loop---strategy-x) [ok](other.md#twice-1)\n'
                    '[gone](missing.md) [no heading](other.md#nowhere) [web](https://x.org)\n'
                    '```\n[in code](missing_too.md)\n# not a heading\n```\n'
                    '`[inline](missing_three.md)` [self](#nowhere-here)\n')
    problems = broken_links(page, root=tmp_path)
    assert [p.split(':')[0] for p in problems] == ['missing.md', 'other.md#nowhere',
                                                  '#nowhere-here']
