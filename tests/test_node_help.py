"""Every node answers ``--help`` without starting ROS, and stays a thin wrapper.

In process: a node's ``main(['--help'])`` returns before ``rclpy.init`` (see
vaa_common.ros_node.run_node), so this needs no DDS and no subprocess.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
NODE_FILES = sorted(p for p in SRC.glob('*/*/*_node.py') if p.name != 'ros_node.py')
#: a node is wiring: parameters, topics, conversions, calls into a core (docs/ARCHITECTURE.md)
MAX_NODE_LINES = 180


def module_name(path: Path) -> str:
    return f'{path.parent.name}.{path.stem}'


def test_there_are_nine_nodes():
    assert len(NODE_FILES) == 9, [p.name for p in NODE_FILES]


@pytest.mark.parametrize('path', NODE_FILES, ids=module_name)
def test_a_node_prints_its_usage_for_help_and_starts_nothing(path, capsys, monkeypatch):
    import rclpy

    def no_ros(*args, **kwargs):
        raise AssertionError('--help started ROS')

    module = importlib.import_module(module_name(path))
    monkeypatch.setattr(rclpy, 'init', no_ros)
    monkeypatch.setattr(sys, 'argv', [path.stem, '--help'])
    module.main(['--help', '--ros-args', '-p', 'x:=1'])
    text = capsys.readouterr().out
    first_line = (module.__doc__ or '').strip().splitlines()[0]
    assert text.startswith(first_line)


@pytest.mark.parametrize('path', NODE_FILES, ids=module_name)
def test_a_node_module_is_short(path):
    lines = len(path.read_text(encoding='utf-8').splitlines())
    assert lines <= MAX_NODE_LINES, f'{path.name}: {lines} lines; move the rules into a core'
