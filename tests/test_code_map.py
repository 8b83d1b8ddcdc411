"""The code map of README.md and docs/ARCHITECTURE.md names files that exist, and every package.

A newcomer finds the estimator's equations, the FSM's rules, the launcher's
supervision and the bag writer from the README alone; this test keeps those
pointers true when code moves.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / 'ros2_ws' / 'src'
PATH = re.compile(r'`([a-z_0-9]+/[a-z_0-9/]+(?:\.py)?/?)`')


def section(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find('\n## ', start + len(heading))
    return text[start:] if end < 0 else text[start:end]


def named_paths(text: str) -> list[str]:
    return [p for p in PATH.findall(text) if p.split('/')[0] in packages() or '.' in p]


def packages() -> set[str]:
    return {p.parent.name for p in SRC.glob('*/package.xml')}


def exists(path: str) -> bool:
    return (SRC / path).exists() or (REPO / path).exists()


@pytest.mark.parametrize('doc, heading', [
    ('README.md', '## Where things are'),
    ('docs/ARCHITECTURE.md', '## Packages'),
])
def test_every_path_the_map_names_exists(doc, heading):
    text = section((REPO / doc).read_text(encoding='utf-8'), heading)
    paths = named_paths(text)
    assert len(paths) >= 5, f'{doc} {heading}: expected a map, found {paths}'
    missing = [p for p in paths if not exists(p)]
    assert missing == [], f'{doc} names paths that do not exist: {missing}'


def test_the_readme_points_at_the_four_places_a_newcomer_looks_for():
    text = section((REPO / 'README.md').read_text(encoding='utf-8'), '## Where things are')
    for path in ('vaa_estimator/vaa_estimator/av_estimator.py',
                 'ground_station_fsm/ground_station_fsm/machine.py',
                 'vaa_launch/vaa_launch/supervise.py', 'vaa_bag/vaa_bag/writer.py'):
        assert f'`{path}`' in text and (SRC / path).is_file(), path


def test_the_architecture_table_lists_every_package_of_the_workspace():
    table = section((REPO / 'docs/ARCHITECTURE.md').read_text(encoding='utf-8'), '## Packages')
    listed = set(re.findall(r'^\| `([a-z_0-9]+)` \|', table, flags=re.MULTILINE))
    assert listed == packages()
