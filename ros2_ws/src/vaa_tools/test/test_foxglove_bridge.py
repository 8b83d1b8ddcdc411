"""The Foxglove view's pure parts: the setpoint pose, the rate limit, and the layout file."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from vaa_common.ros_cdr import message_class
from vaa_tools.foxglove_bridge import SETPOINT_POSE, TOPICS, RateLimit, setpoint_pose_enu

LAYOUT = Path(__file__).resolve().parents[4] / 'docs' / 'foxglove' / 'vaa.json'


def test_a_setpoint_heading_east_in_ned_is_a_pose_along_enu_x():
    position, q = setpoint_pose_enu((1.0, 2.0, -3.0), math.pi / 2)
    assert position == pytest.approx((2.0, 1.0, 3.0))
    assert q == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)


def test_a_setpoint_heading_north_is_a_pose_turned_90_deg_left_in_enu():
    _, (w, x, y, z) = setpoint_pose_enu((0.0, 0.0, 0.0), 0.0)
    assert 2.0 * math.atan2(z, w) == pytest.approx(math.pi / 2)     # ENU yaw 90 deg
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_the_rate_limit_lets_through_one_message_per_period():
    limit = RateLimit(10.0)
    passed = [t for t in (k * 0.01 for k in range(100)) if limit.allow(t)]
    assert len(passed) == 10
    gaps = [b - a for a, b in zip(passed, passed[1:], strict=False)]
    assert all(0.1 - 1e-9 <= g <= 0.11 + 1e-9 for g in gaps)        # one per 0.1 s
    assert all(RateLimit(0.0).allow(k * 1e-6) for k in range(5))      # 0: everything


def _fields(type_name: str) -> dict[str, str]:
    return message_class(type_name).get_fields_and_field_types()


def _check_path(topic_type: str, fields: list[str]) -> None:
    current = topic_type
    for field in fields:
        if field.startswith('@'):
            return                                     # a Foxglove function (.@rpy, .@degrees)
        types = _fields(current)
        assert field in types, f'{current} has no field {field}'
        nested = types[field]
        if '/' in nested:
            current = nested if nested.count('/') == 2 else nested.replace('/', '/msg/')


def test_every_topic_and_field_of_the_layout_exists_in_the_bridge_and_the_messages():
    layout = json.loads(LAYOUT.read_text(encoding='utf-8'))
    known = {**TOPICS, SETPOINT_POSE: 'geometry_msgs/msg/PoseStamped'}
    paths = []
    for panel_id, config in layout['configById'].items():
        for topic in config.get('topics', {}):
            assert topic in known, f'{panel_id}: {topic}'
        for entry in config.get('paths', []):
            paths.append(entry['value'])
        if 'topicPath' in config:
            paths.append(config['topicPath'])
    assert len(paths) >= 20
    for path in paths:
        topic, *fields = path.split('.')
        assert topic in known, path
        _check_path(known[topic], fields)
    # every panel of the mosaic is configured, and every configured panel is placed
    placed = set(re.findall(r'"([A-Za-z0-9]+![A-Za-z0-9]+)"', json.dumps(layout['layout'])))
    assert placed == set(layout['configById'])
