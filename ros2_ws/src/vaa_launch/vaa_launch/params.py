"""Parameter values and parameter files as the launcher passes them to rcl (pure).

Parameter files are not passed as they are: a file keyed by a bare node name
(``sim: {ros__parameters: ...}``, as this project's config files are) would
not apply to a node in a namespace (rcl matches the key against the fully
qualified name ``/uav/sim``). The launcher picks the sections meant for the
node (``/**``, the node's name or its fully qualified name, wildcards
allowed) and writes each, byte for byte, into a private file keyed ``/**``;
everything on a node's command line is then under one key and the order of
the command line is the order of precedence.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from vaa_launch.errors import GraphError, Loader, Where, yaml_error

_SAFE_PLAIN = re.compile(r'[A-Za-z_/][A-Za-z0-9_./-]*')
_NOT_PLAIN = frozenset({'true', 'false', 'yes', 'no', 'on', 'off', 'y', 'n', 'null', 'nan',
                        'inf', 'infinity', '~'})



def parameter_value(value: Any, where: Where | None = None, fld: str = 'parameter') -> str:
    """A value as ``-p name:=VALUE`` text that rcl reads back with the same type.

    Strings are quoted when rcl would otherwise read them as another type
    (``'true'``, ``'1.5'``, ``''``). Lists must hold one scalar type.

    Raises:
        GraphError: ``None``, a mapping inside a list, or a list of mixed types.
    """
    def fail(problem: str) -> GraphError:
        return where.error(fld, problem) if where else GraphError(f'{fld}: {problem}')

    def scalar(item: Any) -> str:
        if isinstance(item, bool):
            return 'true' if item else 'false'
        if isinstance(item, int):
            return str(item)
        if isinstance(item, float):
            return repr(item)
        if isinstance(item, str):
            if _SAFE_PLAIN.fullmatch(item) and item.lower() not in _NOT_PLAIN:
                return item
            return "'" + item.replace("'", "''") + "'"
        raise fail(f'{item!r} is not a parameter value (bool, integer, float, string or a '
                   f'list of one of them)')

    if isinstance(value, list):
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        if len(kinds) > 1 and kinds != {int, float}:
            raise fail(f'a list parameter holds one type, not {value!r}')
        if float in kinds:
            value = [float(v) for v in value]
        return '[' + ', '.join(scalar(v) for v in value) + ']'
    return scalar(value)


@dataclass(frozen=True)
class ParamSection:
    """One node section of a parameter file.

    Attributes:
        source: the file.
        key: the section's node key, nested namespaces joined (``/**``,
            ``sim``, ``/uav/sim``).
        text: a parameter file with only this section, keyed ``/**``; the
            parameters' text is copied verbatim from the source.
    """

    source: Path
    key: str
    text: str


def _name_matches(pattern: list[str], tokens: list[str]) -> bool:
    if not pattern:
        return not tokens
    head, rest = pattern[0], pattern[1:]
    if head == '**':
        return any(_name_matches(rest, tokens[i:]) for i in range(len(tokens) + 1))
    if not tokens:
        return False
    return (head == '*' or head == tokens[0]) and _name_matches(rest, tokens[1:])


def section_applies(key: str, name: str, fqns: Iterable[str]) -> bool:
    """Whether a parameter file section ``key`` is meant for the node.

    ``key`` is ``/**``, a bare node name (any namespace) or a fully qualified
    name; ``*`` matches one name token and ``**`` any number, as in rcl.
    ``fqns`` are the node's fully qualified names (with and without the
    ``--namespace`` prefix).
    """
    if '/' not in key:
        return key in (name, '*', '**')
    pattern = [t for t in key.split('/') if t]
    return any(_name_matches(pattern, [t for t in fqn.split('/') if t]) for fqn in fqns)


def read_param_sections(path: Path) -> list[ParamSection]:
    """Split a ``node: {ros__parameters: {...}}`` file into its node sections.

    Raises:
        GraphError: the file is missing, not YAML, or not shaped like a
            ROS 2 parameter file.
    """
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise GraphError(f'{path}: cannot read the parameter file: {error.strerror}') from None
    try:
        root = yaml.compose(text, Loader=Loader)
        data = yaml.load(text, Loader=Loader)
    except yaml.YAMLError as error:
        raise yaml_error(str(path), error) from None
    if not isinstance(data, dict) or not isinstance(root, yaml.MappingNode):
        raise GraphError(f'{path}: a parameter file is a mapping of node names to '
                         f'{{ros__parameters: {{...}}}}')
    sections: list[ParamSection] = []

    def walk(node: yaml.MappingNode, value: dict, prefix: str) -> None:
        if len(node.value) != len(value):
            raise GraphError(f'{path}: YAML merge keys (<<) are not supported in a parameter '
                             f'file')
        for (key_node, value_node), (key, sub) in zip(node.value, value.items(), strict=True):
            key = str(key)
            if key == 'ros__parameters':
                if not isinstance(sub, dict):
                    raise GraphError(f'{path}: {prefix or "/"}: ros__parameters must be a '
                                     f'mapping')
                column = key_node.start_mark.column
                body = text[key_node.end_mark.index:value_node.end_mark.index].rstrip()
                section = '"/**":\n' + ' ' * max(column, 1) + 'ros__parameters' + body + '\n'
                try:
                    same = yaml.load(section, Loader=Loader) == {'/**': {key: sub}}
                except yaml.YAMLError:
                    same = False
                if not same:     # aliases or an unusual layout: write the values instead
                    section = yaml.safe_dump({'/**': {key: sub}}, default_flow_style=False,
                                             sort_keys=False)
                sections.append(ParamSection(path, prefix or '/', section))
            elif isinstance(sub, dict) and isinstance(value_node, yaml.MappingNode):
                joined = key if not prefix else '/' + prefix.strip('/') + '/' + key.strip('/')
                walk(value_node, sub, joined)
            else:
                raise GraphError(f"{path}: '{key}' should hold ros__parameters (a node) or "
                                 f'nodes (a namespace), not {sub!r}')

    walk(root, data, '')
    if not sections:
        raise GraphError(f'{path}: no ros__parameters section')
    return sections


