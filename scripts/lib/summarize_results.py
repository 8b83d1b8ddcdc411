"""Count JUnit XML results and stage outcomes into the one closing line of test.sh.

Usage:
    python summarize_results.py RESULTS_DIR [--stage NAME=RC ...]

Every ``*.xml`` file under RESULTS_DIR is read as JUnit XML (pytest's and
colcon's). Each ``--stage NAME=RC`` is a step of test.sh: a stage that exited
non-zero without any recorded failure is counted as one failure of its own,
so a crash before any test ran cannot pass silently. Prints

    N passed, N failed[, N skipped]

last, and exits 1 if anything failed or nothing passed.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Counts:
    """Test outcome counts."""

    passed: int = 0
    failed: int = 0
    skipped: int = 0

    def add(self, other: Counts) -> None:
        """Accumulate another count in place."""
        self.passed += other.passed
        self.failed += other.failed
        self.skipped += other.skipped

    def line(self) -> str:
        """The closing line, ``N passed, N failed[, N skipped]``."""
        text = f'{self.passed} passed, {self.failed} failed'
        return text + (f', {self.skipped} skipped' if self.skipped else '')


def count_junit(path: Path) -> Counts:
    """Count the testcases of one JUnit XML file (an unreadable file is one failure)."""
    counts = Counts()
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        counts.failed += 1
        return counts
    for case in root.iter('testcase'):
        tags = {child.tag for child in case}
        if tags & {'failure', 'error'}:
            counts.failed += 1
        elif 'skipped' in tags:
            counts.skipped += 1
        else:
            counts.passed += 1
    return counts


def summarize(results_dir: Path, stages: dict[str, int]) -> tuple[Counts, list[str]]:
    """Count every XML under ``results_dir``; return the counts and per-stage notes."""
    total = Counts()
    notes: list[str] = []
    per_stage: dict[str, Counts] = {}
    for xml in sorted(results_dir.rglob('*.xml')):
        stage = xml.relative_to(results_dir).parts[0]
        counts = count_junit(xml)
        per_stage.setdefault(stage, Counts()).add(counts)
        total.add(counts)
    for stage, rc in stages.items():
        counts = per_stage.get(stage, Counts())
        notes.append(f'{stage}: {counts.line()}')
        if rc != 0 and counts.failed == 0:
            total.failed += 1
            notes.append(f'{stage}: exited with code {rc} without a recorded test failure')
    return total, notes


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('results_dir', type=Path)
    parser.add_argument('--stage', action='append', default=[], metavar='NAME=RC',
                        help='a test.sh stage and its exit code (results in RESULTS_DIR/NAME)')
    args = parser.parse_args(argv)
    stages: dict[str, int] = {}
    for item in args.stage:
        name, _, rc = item.partition('=')
        stages[name] = int(rc)
    total, notes = summarize(args.results_dir, stages)
    for note in notes:
        print(f'  {note}')
    print(total.line())
    return 0 if total.failed == 0 and total.passed > 0 else 1


if __name__ == '__main__':
    sys.exit(main())
