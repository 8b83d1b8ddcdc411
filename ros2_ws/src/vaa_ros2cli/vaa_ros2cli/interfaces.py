"""``ros2 interface show|list|packages|package`` from the installed files (pure).

Interfaces are found as ros2cli finds them, through ``ament_index_python``: the
``rosidl_interfaces`` resource of the ament index under each prefix of
``AMENT_PREFIX_PATH`` (it lists ``msg/Type.msg`` ...) and the definition file
``<prefix>/share/<pkg>/msg/<Type>.msg``.

``show`` prints the top-level file as written (comments and blank lines kept), and after
every field of a message type that type's definition, indented by one tab per level,
without its comments and blank lines (``--all-comments`` keeps them, ``--no-comments``
drops them at the top level too), as Jazzy's ``ros2 interface show`` does.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from ament_index_python.resources import get_resource, get_resources

from vaa_ros2cli.common import INTERFACE_KINDS, CliError, split_type

PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})
SEPARATOR = '---'
def package_prefix(package: str) -> Path | None:
    """The prefix that installs ``package`` (first in ``AMENT_PREFIX_PATH``), or None."""
    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError:
        return None


def interfaces_by_package() -> dict[str, list[str]]:
    """Package -> its interfaces as ``kind/Name`` (``msg/Twist``), from the ament index."""
    found: dict[str, list[str]] = {}
    for package in sorted(get_resources('rosidl_interfaces')):
        content, _ = get_resource('rosidl_interfaces', package)
        names = set()
        for line in content.splitlines():
            kind, _, file_name = line.strip().partition('/')
            stem, _, ext = file_name.rpartition('.')
            if kind in INTERFACE_KINDS and ext == kind:
                names.add(f'{kind}/{stem}')
        found[package] = sorted(names)
    return found


def interface_path(identifier: str) -> Path:
    """The definition file of ``pkg/msg/Type`` (``pkg/Type`` means a message).

    Raises:
        CliError: invalid name, unknown package or interface.
    """
    package, kind, name = split_type(identifier)
    prefix = package_prefix(package)
    if prefix is None:
        raise CliError(f"Unknown package '{package}'")
    path = prefix / 'share' / package / kind / f'{name}.{kind}'
    if not path.is_file():
        raise CliError(f"Could not find the interface '{package}/{kind}/{name}' ({path})")
    return path


def strip_comment(line: str) -> str:
    """The line without its ``#`` comment (a ``#`` inside quotes is kept), right-stripped."""
    quote = ''
    for index, char in enumerate(line):
        if quote:
            if char == quote:
                quote = ''
        elif char in '"\'':
            quote = char
        elif char == '#':
            return line[:index].rstrip()
    return line.rstrip()


def nested_type(line: str, package: str,
                exists: Callable[[str], bool] | None = None) -> str | None:
    """``pkg/msg/Type`` of the message a definition line declares a field of, else None.

    Constants and primitive (array) fields give None; ``Type`` without a package means
    the same package, and a bare ``Header`` is ``std_msgs/Header`` when the package has
    none of its own.
    """
    text = strip_comment(line).strip()
    if not text or text == SEPARATOR:
        return None
    parts = text.split(None, 1)
    if len(parts) < 2:
        return None
    type_token, rest = parts
    if re.match(r'^[A-Za-z][A-Za-z0-9_]*\s*=', rest):
        return None  # a constant
    base = re.sub(r'\[.*\]$', '', type_token)
    base = re.sub(r'<=\d+$', '', base)
    if base in PRIMITIVE_TYPES:
        return None
    if '/' in base:
        pieces = base.split('/')
        return f'{pieces[0]}/msg/{pieces[-1]}'
    if base == 'Header' and (exists is None or not exists(f'{package}/msg/Header')):
        return 'std_msgs/msg/Header'
    return f'{package}/msg/{base}'


def _exists(identifier: str) -> bool:
    try:
        interface_path(identifier)
    except CliError:
        return False
    return True


def show_lines(identifier: str, all_comments: bool = False,
               no_comments: bool = False) -> list[str]:
    """The lines ``ros2 interface show`` prints for an interface.

    Raises:
        CliError: the interface or one of its nested types cannot be found.
    """
    return list(_show(identifier, comments=all_comments or not no_comments,
                      nested_comments=all_comments, level=0))


def _show(identifier: str, comments: bool, nested_comments: bool,
          level: int) -> Iterator[str]:
    package = split_type(identifier)[0]
    text = interface_path(identifier).read_text(encoding='utf-8')
    for raw in text.splitlines():
        line = raw.rstrip()
        shown = line if comments else strip_comment(line).strip()
        if shown or comments:
            yield ('\t' * level + shown) if shown else ''
        nested = nested_type(line, package, _exists)
        if nested:
            yield from _show(nested, nested_comments, nested_comments, level + 1)


def show(args: argparse.Namespace) -> int:
    """``ros2 interface show TYPE`` (``-`` reads the type from stdin)."""
    identifier = args.type
    if identifier == '-':
        if sys.stdin.isatty():
            raise CliError('expected stdin pipe')
        identifier = sys.stdin.readline().strip()
    if not identifier:
        raise CliError('the passed value is empty')
    for line in show_lines(identifier, all_comments=args.all_comments,
                           no_comments=args.no_comments):
        print(line)
    return 0


def _kinds(args: argparse.Namespace) -> list[str]:
    chosen = [kind for kind, flag in (('msg', args.only_msgs), ('srv', args.only_srvs),
                                      ('action', args.only_actions)) if flag]
    return chosen or list(INTERFACE_KINDS)


def list_all(args: argparse.Namespace) -> int:
    """``ros2 interface list``: ``Messages:``, ``Services:``, ``Actions:`` sections."""
    found = interfaces_by_package()
    titles = {'msg': 'Messages:', 'srv': 'Services:', 'action': 'Actions:'}
    for kind in _kinds(args):
        print(titles[kind])
        for package in sorted(found):
            for name in found[package]:
                if name.startswith(kind + '/'):
                    print(f'    {package}/{name}')
    return 0


def packages(args: argparse.Namespace) -> int:
    """``ros2 interface packages``: packages that provide interfaces (of the chosen kinds)."""
    kinds = _kinds(args)
    for package, names in sorted(interfaces_by_package().items()):
        if any(name.split('/')[0] in kinds for name in names):
            print(package)
    return 0


def package(args: argparse.Namespace) -> int:
    """``ros2 interface package PKG``: that package's interfaces."""
    found = interfaces_by_package()
    if args.package_name not in found:
        raise CliError(f"Unknown package '{args.package_name}'")
    for name in found[args.package_name]:
        print(f'{args.package_name}/{name}')
    return 0
