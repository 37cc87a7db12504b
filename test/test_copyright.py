# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
ament_copyright, as ros2/examples runs it: every source file starts with a copyright notice.

ament_copyright is not on PyPI (ament_flake8 and ament_pep257 are): where it is importable (a
ROS install, package.xml's test_depend) its own main() runs; elsewhere ``copyright_errors``
applies its rules for the license this package declares (Apache-2.0), read from ament_lint's
ament_copyright (parser.py, crawler.py, template/apache2_header.txt): the files it would crawl,
the first comment block after a shebang or coding line, a ``Copyright <years> <holder>`` line in
it and, after that line, the Apache-2.0 header text in order, whitespace aside.
"""

import os
from pathlib import Path
import re

from linters import CHECKED, ROOT
import pytest

try:
    from ament_copyright.main import main as ament_copyright_main
except ImportError:   # not on PyPI: the same rules below
    ament_copyright_main = None

APACHE2_HEADER = """{copyright}

Licensed under the Apache License, Version 2.0 (the "License");
you may not use this file except in compliance with the License.
You may obtain a copy of the License at

    http://www.apache.org/licenses/LICENSE-2.0

Unless required by applicable law or agreed to in writing, software
distributed under the License is distributed on an "AS IS" BASIS,
WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
See the License for the specific language governing permissions and
limitations under the License."""
_YEARS = r'(?:\d{4}|\d{4}-\d{4})'
COPYRIGHT = re.compile(r'^[^\n\r]?\s*(?:\\copyright\s*)?copyright(?:\s+\(c\))?\s+'
                       rf'({_YEARS}(?:,\s*{_YEARS})*),?\s+([^\n\r]+)$',
                       re.DOTALL | re.MULTILINE | re.IGNORECASE)


def _files(paths, excludes):
    """Yield the .py files ament_copyright crawls (no setup.py by package.xml, no . or _ dir)."""
    excluded = {os.path.realpath(p) for p in excludes}
    for path in map(Path, paths):
        if path.is_file():
            candidates = [path] if path.suffix == '.py' else []
        else:
            candidates = []
            for folder, dirs, names in os.walk(path):
                if 'AMENT_IGNORE' in dirs + names:
                    dirs[:] = []
                    continue
                dirs[:] = sorted(d for d in dirs if d[0] not in '._')
                candidates += [Path(folder, n) for n in sorted(names) if n.endswith('.py')
                               and not (n == 'setup.py'
                                        and Path(folder, 'package.xml').exists())]
        yield from (c for c in candidates if os.path.realpath(c) not in excluded)


def _first_comment_block(text):
    lines = text.splitlines()
    i = 0
    while i < len(lines) and lines[i].startswith('#') and (
            lines[i].startswith('#!') or 'coding=' in lines[i] or 'coding:' in lines[i]):
        i += 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    while i < len(lines) and not lines[i].startswith('#'):
        i += 1   # ament's get_comment_block: the first comment block from there on
    block = []
    while i < len(lines) and lines[i].startswith('#'):
        block.append(lines[i][2:])
        i += 1
    return '\n'.join(block)


def _words(text):
    return ' '.join(text.split())


def copyright_errors(paths, excludes=()):
    """Return ['path: reason'] for every crawled file without a notice and an Apache-2.0 header."""
    sections = [s.strip() for s in _words(APACHE2_HEADER).split('{copyright}') if s.strip()]
    errors = []
    for path in _files(paths, excludes):
        text = path.read_text(encoding='utf-8')
        if not text:
            continue   # 'file empty' is no error for ament_copyright either
        block = _first_comment_block(text)
        notices, rest = [], block
        while (notice := COPYRIGHT.search(rest)):
            notices.append(notice.group(2))
            rest = rest[notice.end(2):]
        if not notices:
            errors.append(f'{path}: could not find copyright notice')
            continue
        remaining = _words('{copyright}' + rest)
        last = -1
        for section in sections:
            at = remaining.find(section)
            if at == -1 or at <= last:
                errors.append(f'{path}: copyright={", ".join(notices)}, license=<unknown>')
                break
            last = at
    return errors


def _check(monkeypatch, paths, excludes=()):
    monkeypatch.chdir(ROOT)
    if ament_copyright_main is not None:
        argv = [*paths, '--exclude', *excludes] if excludes else list(paths)
        assert ament_copyright_main(argv=argv) == 0, 'Found errors'
    else:
        errors = copyright_errors(paths, excludes)
        assert not errors, 'Found errors:\n' + '\n'.join(errors)


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright(monkeypatch):
    _check(monkeypatch, CHECKED)


@pytest.mark.copyright
@pytest.mark.linter
def test_the_fallback_check_refuses_what_ament_copyright_refuses(tmp_path):
    good = APACHE2_HEADER.format(copyright='Copyright 2026 ved_bridge_sim developers')
    header = '\n'.join(('# ' + line).rstrip() for line in good.splitlines())
    cases = {
        'ok.py': header + '\n\n"""Doc."""\n',
        'shebang.py': '#!/usr/bin/env python3\n' + header + '\n',
        'none.py': '"""Doc."""\n',
        'mit.py': '# Copyright 2026 x\n#\n# Permission is hereby granted, free of charge\n',
        'late.py': 'import os\n' + header + '\n',   # ament too finds the first comment block
        'no_header.py': 'import os\n# a comment\n',
        'empty.py': '',
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
    (tmp_path / '_skipped').mkdir()
    (tmp_path / '_skipped' / 'bad.py').write_text('x = 1\n')
    found = sorted(e.split(': ', 1)[1] + ' ' + Path(e.split(': ')[0]).name
                   for e in copyright_errors([tmp_path]))
    assert found == ['copyright=x, license=<unknown> mit.py',
                     'could not find copyright notice no_header.py',
                     'could not find copyright notice none.py']
