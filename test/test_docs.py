"""
The documentation's own checks: links resolve, the module tree is complete, the README is short.

* Links: every relative markdown link ``[text](target)`` in ``README.md`` and ``docs/*.md``
  names an existing file (relative to the page), and a ``#anchor`` (alone or after a ``.md``
  file) names a heading of that page by its GitHub slug (lower case, punctuation but ``-`` and
  ``_`` removed, spaces to ``-``, ``-1``, ``-2`` ... for repeated headings). External links
  (``http://``, ``https://``, ``mailto:``) are skipped: the tests run offline. Images count as
  links. Text inside fenced code blocks and inline code is not parsed.
* Module tree: the first fenced block of ``docs/architecture.md`` that starts with
  ``humanoid_vs_ros/`` is the tree. Rule: one entry per line, indented two spaces per level; the
  first word of a line is its name; a name ending in ``/`` is a folder, any other name a file in
  the folder of the nearest less-indented folder line above it. Every ``humanoid_vs_ros/**/*.py``
  but ``__init__.py`` must appear by its path relative to the package built that way (an
  ``__init__.py`` may be listed, and then must exist), and every listed file and folder must
  exist, so the tree can neither miss nor invent a module.
* ``README.md`` has at most 200 lines.
"""

from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'humanoid_vs_ros'
PAGES = [ROOT / 'README.md'] + sorted((ROOT / 'docs').glob('*.md'))
README_MAX_LINES = 200
EXTERNAL = ('http://', 'https://', 'mailto:')
FENCE = re.compile(r'^\s*(```|~~~)')
LINK = re.compile(r'!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]*)>?(?:\s+"[^"]*")?\s*\)')
INLINE_CODE = re.compile(r'(`+)(?:(?!\1).)+?\1', re.S)


def prose(text: str) -> str:
    """Return ``text`` without fenced code blocks and inline code (kept as blank lines)."""
    lines, fenced = [], False
    for line in text.split('\n'):
        if FENCE.match(line):
            fenced = not fenced
            lines.append('')
        else:
            lines.append('' if fenced else line)
    return INLINE_CODE.sub('', '\n'.join(lines))


def slug(heading: str) -> str:
    """Return GitHub's anchor of a heading's text (before de-duplication)."""
    text = re.sub(r'`([^`]*)`', r'\1', heading.strip()).lower()
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', text)
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors(path: Path) -> set:
    """Return every heading anchor of a markdown file, with GitHub's ``-N`` suffixes."""
    seen, result = {}, set()
    fenced = False
    for line in path.read_text(encoding='utf-8').split('\n'):
        if FENCE.match(line):
            fenced = not fenced
            continue
        match = None if fenced else re.match(r'^#{1,6}\s+(.*?)\s*#*\s*$', line)
        if match:
            base = slug(match.group(1))
            n = seen.get(base, 0)
            result.add(base if n == 0 else f'{base}-{n}')
            seen[base] = n + 1
    return result


def links(path: Path) -> list:
    """Return the link targets of a markdown file (code excluded)."""
    return LINK.findall(prose(path.read_text(encoding='utf-8')))


def broken_links(path: Path) -> list:
    """Return ``target: reason`` for every relative link of ``path`` that does not resolve."""
    bad = []
    for target in links(path):
        if not target or target.startswith(EXTERNAL):
            continue
        file_part, _, anchor = target.partition('#')
        dest = path if not file_part else (path.parent / file_part).resolve()
        if not dest.exists():
            bad.append(f'{target}: no file {dest}')
        elif anchor and dest.suffix == '.md' and anchor not in anchors(dest):
            bad.append(f'{target}: no heading #{anchor} in {dest.name}')
    return bad


@pytest.mark.parametrize('page', PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page):
    assert broken_links(page) == []


def tree_entries(text: str) -> tuple:
    """Return (files, folders) of the module tree, as paths relative to the package."""
    block, inside = None, False
    for line in text.split('\n'):
        if FENCE.match(line):
            if inside:
                break
            inside, block = True, []
            continue
        if inside:
            block.append(line)
            if len(block) == 1 and line.strip() != 'humanoid_vs_ros/':
                inside, block = False, None
    assert block, 'docs/architecture.md has no tree block starting with humanoid_vs_ros/'
    files, folders, stack = set(), set(), []
    for line in block[1:]:
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip(' '))
        assert indent % 2 == 0 and indent >= 2, f'tree line not indented by levels: {line!r}'
        level = indent // 2 - 1
        assert level <= len(stack), f'tree line indented too deep: {line!r}'
        del stack[level:]
        name = line.split()[0]
        path = '/'.join(stack + [name.rstrip('/')])
        if name.endswith('/'):
            folders.add(path)
            stack.append(name.rstrip('/'))
        else:
            files.add(path)
    return files, folders


def test_architecture_tree_lists_every_module_and_nothing_else():
    files, folders = tree_entries((ROOT / 'docs' / 'architecture.md').read_text(encoding='utf-8'))
    modules = {p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob('*.py')
               if '__pycache__' not in p.parts}
    missing = sorted(m for m in modules if m not in files and Path(m).name != '__init__.py')
    invented = sorted(f for f in files if not (PACKAGE / f).is_file())
    invented += sorted(d + '/' for d in folders if not (PACKAGE / d).is_dir())
    assert missing == [], f'modules missing from the tree: {missing}'
    assert invented == [], f'tree entries that do not exist: {invented}'


def test_readme_is_short():
    lines = (ROOT / 'README.md').read_text(encoding='utf-8').count('\n')
    assert lines <= README_MAX_LINES
