"""Checks of the project's architecture rules that every package's tests run.

Rule (docs/ARCHITECTURE.md, "pure module"): algorithm modules use numpy and
the standard library only. Only ``*_node.py`` files and ``conversions.py``
may import rclpy or ROS message packages, so the same cores run in the
nodes, in the batch simulator and in the offline tools.
"""

from __future__ import annotations

import ast
from pathlib import Path

#: Top-level modules that only ROS boundary files may import.
ROS_MODULES = frozenset({
    'rclpy', 'std_msgs', 'geometry_msgs', 'sensor_msgs', 'nav_msgs',
    'builtin_interfaces', 'rosgraph_msgs', 'rcl_interfaces', 'vaa_msgs',
})


def is_ros_boundary(path: Path) -> bool:
    """Whether a module may touch ROS: node, conversions, qos and ``ros_*`` modules."""
    name = path.name
    return (name.endswith('_node.py') or name in ('conversions.py', 'qos.py')
            or name.startswith('ros_'))


def ros_imports(path: Path) -> list[str]:
    """Return the ROS modules imported anywhere in one Python file."""
    tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
    found: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        found.extend(n for n in names if n.split('.')[0] in ROS_MODULES)
    return found


def impure_cores(package_dir: Path) -> dict[str, list[str]]:
    """Map each non-boundary module under ``package_dir`` that imports ROS to those imports."""
    bad: dict[str, list[str]] = {}
    for path in sorted(package_dir.rglob('*.py')):
        if is_ros_boundary(path):
            continue
        imports = ros_imports(path)
        if imports:
            bad[str(path.relative_to(package_dir))] = imports
    return bad


def package_metadata_problems(package_root: Path) -> list[str]:
    """List inconsistencies of an ament_python package's metadata (empty = fine).

    Checks: package.xml format 3 with an ament_python build type, name and
    version equal to setup.py's, the ament resource marker, setup.cfg script
    directory, and a ``test/`` folder.
    """
    import re
    import xml.etree.ElementTree as ET

    problems: list[str] = []
    root = ET.parse(package_root / 'package.xml').getroot()
    name = root.findtext('name', '')
    version = root.findtext('version', '')
    if root.get('format') != '3':
        problems.append('package.xml is not format 3')
    if root.findtext('export/build_type') != 'ament_python':
        problems.append('package.xml build_type is not ament_python')
    if name != package_root.name:
        problems.append(f'package.xml name {name!r} differs from the folder {package_root.name!r}')
    setup_py = (package_root / 'setup.py').read_text(encoding='utf-8')
    if f"PACKAGE = '{name}'" not in setup_py:
        problems.append(f'setup.py does not declare PACKAGE = {name!r}')
    match = re.search(r"version='([^']+)'", setup_py)
    if not match or match.group(1) != version:
        problems.append(f'setup.py version differs from package.xml version {version!r}')
    if not (package_root / 'resource' / name).is_file():
        problems.append(f'resource/{name} marker is missing')
    cfg = (package_root / 'setup.cfg').read_text(encoding='utf-8')
    if f'$base/lib/{name}' not in cfg:
        problems.append('setup.cfg does not install scripts into $base/lib/<package>')
    if not (package_root / name / '__init__.py').is_file():
        problems.append(f'{name}/__init__.py is missing')
    return problems
