# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The docs are reference: short pages, links that resolve, a results table that is generated."""

from pathlib import Path
import re
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / 'docs'
PAGES = [ROOT / 'README.md', *sorted(DOCS.rglob('*.md'))]
# written by hand (the run folders under docs/results hold what the tools wrote, as they wrote it)
WRITTEN = [
    ROOT / 'README.md',
    *sorted(DOCS.glob('*.md')),
    *sorted(DOCS.glob('results/history/*.md')),
]
MAX_LINES = 300
LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def test_no_page_of_the_docs_is_longer_than_a_reader_can_hold():
    long = {
        str(page.relative_to(ROOT)): n
        for page in PAGES
        if (n := len(page.read_text(encoding='utf-8').splitlines())) > MAX_LINES
    }
    assert long == {}


def test_every_relative_link_of_the_docs_leads_to_a_file_that_is_there():
    broken = [
        f'{page.relative_to(ROOT)}: {target}'
        for page in WRITTEN
        for target in LINK.findall(page.read_text(encoding='utf-8'))
        if '://' not in target and not (page.parent / target).exists()
    ]
    assert broken == []


def test_the_results_table_is_the_one_its_command_prints_from_the_archived_runs():
    printed = subprocess.run(
        [sys.executable, str(ROOT / 'bench' / 'results_table.py'), str(DOCS / 'results')],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    page = (DOCS / 'results.md').read_text(encoding='utf-8')
    shown = re.search(r'<!-- results-table -->\n(.*?)<!-- /results-table -->', page, re.DOTALL)
    assert shown is not None, 'docs/results.md lost its results-table markers'
    assert shown.group(1).strip() == printed.strip()
    assert '| 1 | online, loso |' in printed  # the default study's online figure is in it
