"""The phone protocol refuses every malformed message by name and maps tilt like RC sticks."""

from __future__ import annotations

import json
import math

import pytest

from ground_station_fsm import phone_protocol as proto
from ground_station_fsm.phone_protocol import (
    Button,
    Control,
    Hello,
    PhoneMapping,
    ProtocolError,
    TakeOver,
    command_from_control,
    parse,
    velocity_from_tilt,
)


def control(**fields) -> str:
    message = {'type': 'control', 'seq': 1, 'tilt': {'forward': 0.0, 'right': 0.0}}
    message.update(fields)
    return json.dumps(message)


def refused(frame) -> ProtocolError:
    with pytest.raises(ProtocolError) as info:
        parse(frame)
    return info.value


def test_each_message_type_parses_into_its_dataclass():
    assert parse('{"type":"hello","token":"abc","protocol":1,"client":"Pixel"}') == \
        Hello('abc', 1, 'Pixel')
    assert parse('{"type":"button","name":"land"}') == Button('land')
    assert parse('{"type":"takeover"}') == TakeOver()
    c = parse(control(up=0.2, yaw_rate=-0.5, yaw_lock=False, t=1.7e12))
    assert isinstance(c, Control)
    assert (c.seq, c.tilt, c.velocity_c, c.up, c.yaw_rate, c.yaw_lock) == \
        (1, (0.0, 0.0), None, 0.2, -0.5, False)
    assert c.client_time_ms == 1.7e12


@pytest.mark.parametrize('frame, field', [
    ('not json', ''),
    ('[1, 2]', ''),
    ('{"type": "fly"}', 'type'),
    ('{"token": "x"}', 'type'),
    ('{"type": "button", "name": "flip"}', 'name'),
    ('{"type": "button", "name": "land", "force": true}', 'force'),
    ('{"type": "hello", "token": 5, "protocol": 1}', 'token'),
    ('{"type": "hello", "token": "t", "protocol": 2}', 'protocol'),
    ('{"type": "hello", "token": "t", "protocol": true}', 'protocol'),
    ('{"type": "hello", "token": "' + 'x' * 200 + '", "protocol": 1}', 'token'),
])
def test_malformed_messages_are_refused_naming_the_field(frame, field):
    assert refused(frame).field == field


@pytest.mark.parametrize('fields, field', [
    ({'seq': -1}, 'seq'),
    ({'seq': 2 ** 32}, 'seq'),
    ({'seq': 1.5}, 'seq'),
    ({'seq': True}, 'seq'),
    ({'tilt': {'forward': 'up', 'right': 0}}, 'tilt.forward'),
    ({'tilt': {'forward': 0.1}}, 'tilt.right'),
    ({'tilt': {'forward': 2.0, 'right': 0}}, 'tilt.forward'),
    ({'tilt': {'forward': 0, 'right': 0, 'spin': 1}}, 'tilt.spin'),
    ({'tilt': [0, 0]}, 'tilt'),
    ({'up': 1e300}, 'up'),
    ({'up': 10 ** 400}, 'up'),
    ({'yaw_rate': False}, 'yaw_rate'),
    ({'yaw_lock': 1}, 'yaw_lock'),
    ({'t': -5}, 't'),
    ({'velocity': {'forward': 0, 'right': 0}}, 'velocity'),
])
def test_control_fields_are_checked_for_type_range_and_presence(fields, field):
    assert refused(control(**fields)).field == field


@pytest.mark.parametrize('text', ['NaN', 'Infinity', '-Infinity', '1e999'])
def test_non_finite_numbers_are_refused(text):
    frame = '{"type":"control","seq":1,"tilt":{"forward":' + text + ',"right":0}}'
    error = refused(frame)
    assert 'number' in error.reason or 'finite' in error.reason


def test_a_control_needs_exactly_one_of_tilt_and_velocity():
    assert refused('{"type":"control","seq":1}').field == 'tilt'
    both = {'type': 'control', 'seq': 1, 'tilt': {'forward': 0, 'right': 0},
            'velocity': {'forward': 0, 'right': 0}}
    assert refused(json.dumps(both)).field == 'velocity'


def test_oversize_binary_and_deeply_nested_frames_are_refused():
    assert 'longer' in refused(' ' * (proto.MAX_MESSAGE_BYTES + 1)).reason
    assert 'binary' in refused(b'{"type":"takeover"}').reason
    assert refused('[' * 2000 + ']' * 2000).field == ''
    assert refused('{"a":' * 800 + '1' + '}' * 800).field == ''


def test_client_names_lose_control_characters():
    hello = parse(json.dumps({'type': 'hello', 'token': 't', 'protocol': 1,
                              'client': 'a\x1b[31mb\n'}))
    assert hello.client == 'a[31mb'


def test_tilt_has_a_deadzone_then_grows_linearly_to_max_speed():
    m = PhoneMapping(deadzone=0.1, full_tilt=0.5, max_speed=2.0)
    assert velocity_from_tilt(0.09, -0.09, m) == (0.0, 0.0)
    assert velocity_from_tilt(0.3, 0.0, m) == pytest.approx((1.0, 0.0))
    assert velocity_from_tilt(-0.3, 0.0, m) == pytest.approx((-1.0, 0.0))
    assert velocity_from_tilt(0.0, 0.9, m) == pytest.approx((0.0, 2.0))
    vx, vy = velocity_from_tilt(0.9, 0.9, m)          # both axes full: limited in norm
    assert math.hypot(vx, vy) == pytest.approx(2.0)
    assert vx == pytest.approx(vy)


def test_tipping_forward_flies_forward_and_right_edge_down_flies_right():
    m = PhoneMapping()
    command = command_from_control(parse(control(tilt={'forward': 0.4, 'right': 0.0})), m)
    assert command.velocity_c[0] > 0.5 and command.velocity_c[1] == 0.0
    command = command_from_control(parse(control(tilt={'forward': 0.0, 'right': 0.4})), m)
    assert command.velocity_c[1] > 0.5 and command.velocity_c[0] == 0.0


def test_limits_clip_joystick_climb_and_yaw_rate():
    m = PhoneMapping(max_speed=1.0, max_climb=0.5, max_yaw_rate=1.0)
    frame = json.dumps({'type': 'control', 'seq': 1, 'velocity': {'forward': 5, 'right': 0},
                        'up': 3.0, 'yaw_rate': 4.0, 'yaw_lock': False})
    c = command_from_control(parse(frame), m)
    assert c.velocity_c == pytest.approx((1.0, 0.0, -0.5))      # climbing is -z in {C}
    assert (c.yaw_rate, c.yaw_lock) == (1.0, False)


def test_a_missing_yaw_input_keeps_the_heading_instead_of_turning_north():
    c = command_from_control(parse(control(yaw_lock=False)), PhoneMapping())
    assert (c.yaw_lock, c.yaw_rate) == (True, 0.0)
    c = command_from_control(parse(control(yaw_lock=False, yaw=4.0)), PhoneMapping())
    assert (c.yaw_lock, c.yaw) == (False, pytest.approx(4.0 - 2 * math.pi))
    twist = {'forward': 0.0, 'right': 0.0, 'twist': 0.5}
    c = command_from_control(parse(control(yaw_lock=False, tilt=twist)), PhoneMapping())
    assert c.yaw_rate == pytest.approx(1.0) and not c.yaw_lock
    c = command_from_control(parse(control(yaw_lock=True, tilt=twist)), PhoneMapping())
    assert (c.yaw_lock, c.yaw_rate) == (True, 0.0)


def test_mapping_parameters_outside_their_ranges_are_named():
    with pytest.raises(ValueError, match='max_speed'):
        PhoneMapping(max_speed=9.0).check()
    with pytest.raises(ValueError, match='full_tilt'):
        PhoneMapping(deadzone=0.3, full_tilt=0.2).check()


def test_server_messages_encode_nan_as_null():
    assert json.loads(proto.encode({'a': float('nan'), 'b': [1.0, float('inf')]})) == \
        {'a': None, 'b': [1.0, None]}
