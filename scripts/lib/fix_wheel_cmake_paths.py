"""Rewrite build-container paths in the ROS 2 wheels' CMake exports (idempotent).

Why: the ``ros-jazzy-*`` wheels on PyPI were built in a manylinux container.
Their exported CMake targets (``share/<pkg>/cmake/*Export.cmake``) name the
container's Python and numpy include directories, which do not exist here:

    /opt/python/cp311-cp311/include/python3.11
    /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include

CMake refuses to generate with "Imported target ... includes non-existent
path", so ``rosidl_generate_interfaces`` fails for our own messages. This
script replaces both with this interpreter's include directory and
``numpy.get_include()``. Running it again changes nothing.

Usage: python fix_wheel_cmake_paths.py PREFIX   (PREFIX = the venv root)
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

CONTAINER_PREFIX = '/opt/python/cp311-cp311'


def replacements() -> dict[str, str]:
    """Map each container path to the path that exists on this machine."""
    numpy_include = CONTAINER_PREFIX + '/lib/python3.11/site-packages/numpy/_core/include'
    return {
        numpy_include: numpy.get_include(),
        CONTAINER_PREFIX + '/include/python3.11': sysconfig.get_paths()['include'],
    }


def fix_tree(prefix: Path) -> int:
    """Rewrite every ``*.cmake`` file under ``prefix/share``; return how many changed."""
    mapping = replacements()
    changed = 0
    for path in sorted((prefix / 'share').rglob('*.cmake')):
        text = path.read_text(encoding='utf-8', errors='surrogateescape')
        if CONTAINER_PREFIX not in text:
            continue
        for old, new in mapping.items():
            text = text.replace(old, new)
        path.write_text(text, encoding='utf-8', errors='surrogateescape')
        changed += 1
    return changed


def main(argv: list[str]) -> int:
    """Command-line entry point."""
    if len(argv) != 2 or argv[1] in ('-h', '--help'):
        print(__doc__)
        return 0 if len(argv) == 2 else 2
    prefix = Path(argv[1])
    if not (prefix / 'share').is_dir():
        print(f'fix_wheel_cmake_paths: no share/ directory under {prefix}', file=sys.stderr)
        return 1
    for new in replacements().values():
        if not Path(new).is_dir():
            print(f'fix_wheel_cmake_paths: {new} does not exist', file=sys.stderr)
            return 1
    changed = fix_tree(prefix)
    if changed:
        print(f'fixed container include paths in {changed} CMake files')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
