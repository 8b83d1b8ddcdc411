"""``$(find-pkg-share PKG)``, ``$(env NAME)`` and ``ros2 run``'s executable lookup (pure).

These resolve against the environment the launcher will give its children (an explicit
``env`` mapping: a graph or a test may set ``AMENT_PREFIX_PATH``), which
``ament_index_python`` cannot do: it reads only this process's ``os.environ``. The
layout is the ament index's: ``<prefix>/share/ament_index/resource_index/packages/<pkg>``
marks a package, ``<prefix>/share/<pkg>`` is its share, ``<prefix>/lib/<pkg>`` holds its
executables.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path

from vaa_launch.errors import GraphError

_SUBSTITUTION = re.compile(r'\$\(([^()]*)\)')



def ament_prefixes(env: Mapping[str, str]) -> list[Path]:
    """The install prefixes of ``AMENT_PREFIX_PATH``, in order."""
    return [Path(p) for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def find_package_prefix(package: str, env: Mapping[str, str]) -> Path:
    """The prefix that holds ``package`` (its ament index marker), like ``ros2 pkg prefix``.

    Raises:
        GraphError: no prefix of ``AMENT_PREFIX_PATH`` has the package.
    """
    prefixes = ament_prefixes(env)
    for prefix in prefixes:
        if (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
                ).is_file():
            return prefix
    if not prefixes:
        raise GraphError(f"package '{package}' not found: AMENT_PREFIX_PATH is empty "
                         f'(source scripts/env.sh)')
    raise GraphError(f"package '{package}' not found in AMENT_PREFIX_PATH")


def find_package_share(package: str, env: Mapping[str, str]) -> Path:
    """``$(find-pkg-share package)``: ``<prefix>/share/<package>``."""
    return find_package_prefix(package, env) / 'share' / package


def find_executable(package: str, executable: str, env: Mapping[str, str]) -> Path:
    """The file ``ros2 run package executable`` runs: ``<prefix>/lib/<package>/<executable>``.

    Raises:
        GraphError: the package or the executable is not there; names those that are.
    """
    folder = find_package_prefix(package, env) / 'lib' / package
    path = folder / executable
    if path.is_file() and os.access(path, os.X_OK):
        return path
    found = sorted(p.name for p in folder.iterdir()
                   if p.is_file() and os.access(p, os.X_OK)) if folder.is_dir() else []
    have = f"; it has: {', '.join(found)}" if found else '; it has no executables'
    raise GraphError(f"package '{package}' has no executable '{executable}' in {folder}{have}")


def substitute(text: str, env: Mapping[str, str]) -> str:
    """Expand ``$(find-pkg-share PKG)`` and ``$(env NAME)`` in ``text``.

    Raises:
        GraphError: an unknown substitution, an unknown package or an unset variable.
    """
    def expand(match: re.Match) -> str:
        words = match.group(1).split()
        if len(words) == 2 and words[0] == 'find-pkg-share':
            return str(find_package_share(words[1], env))
        if len(words) == 2 and words[0] == 'env':
            if words[1] not in env:
                raise GraphError(f'$(env {words[1]}): the variable is not set')
            return env[words[1]]
        raise GraphError(f'unknown substitution $({match.group(1)}) '
                         f'(known: $(find-pkg-share PKG), $(env NAME))')
    return _SUBSTITUTION.sub(expand, text)


