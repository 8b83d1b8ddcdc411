"""The launcher's error, exit codes and YAML loading, shared by its modules (pure)."""

from __future__ import annotations

import re

import yaml

#: Exit codes of the launcher.
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


class GraphError(Exception):
    """A graph file, a parameter file or an option is wrong; the message names what and where."""


class Loader(yaml.SafeLoader):
    """YAML loader for graph and parameter files.

    Like ``SafeLoader``, but a duplicate key is an error (PyYAML silently keeps
    the last one) and ``1e-3`` (an exponent without a dot) is a float, as rcl
    reads it, not a string.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        """Build a mapping, refusing a key that appears twice."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, str | int | float | bool):
                continue
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def yaml_error(source: str, error: yaml.YAMLError) -> GraphError:
    """A PyYAML error as a :class:`GraphError` naming the file, line and column."""
    mark = getattr(error, 'problem_mark', None)
    problem = getattr(error, 'problem', None) or str(error)
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    return GraphError(f'{source}: not valid YAML: {problem}{where}')


class Where:
    """Context of a validation message: the file and the node (or top-level field)."""

    def __init__(self, source: str, node: str | None = None) -> None:
        """Remember the file (``source``) and the node being validated, if any."""
        self.source = source
        self.node = node

    def error(self, fld: str, problem: str) -> GraphError:
        """The error of field ``fld``: ``file: node 'name': field: problem``."""
        node = f"node '{self.node}': " if self.node else ''
        return GraphError(f'{self.source}: {node}{fld}: {problem}')
