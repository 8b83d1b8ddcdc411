"""Every vaa_msgs message has the contract fields, constants and documentation.

The contract is docs/ARCHITECTURE.md ("Messages"). Removing or retyping a
field there, or forgetting its units comment, fails these tests.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

MSG_DIR = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src' / 'vaa_msgs' / 'msg'

VEC = 'geometry_msgs/Vector3'
QUAT = 'geometry_msgs/Quaternion'
HEADER = 'std_msgs/Header'

CONTRACT_FIELDS: dict[str, dict[str, str]] = {
    'EstimatorState': {
        'header': HEADER, 'attitude': QUAT, 'attitude_body_filter': QUAT,
        'attitude_inertial_filter': QUAT, 'velocity_body': VEC, 'velocity_world': VEC,
        'position_world': VEC, 'wind_world': VEC, 'gyro_bias': VEC, 'accel_bias': VEC,
        'angular_velocity': VEC,
        'initialized': 'boolean', 'inertial_aiding': 'boolean', 'status': 'uint8',
        'drag_coefficient': 'double', 'drag_adapting': 'boolean',
    },
    'VelocityMeasurement': {
        'header': HEADER, 'velocity_world': VEC, 'world_valid': 'boolean',
        'velocity_body': VEC, 'body_valid': 'boolean', 'source': 'uint8',
    },
    'TrajectorySetpoint': {
        'header': HEADER, 'mode': 'uint8', 'position': VEC, 'velocity': VEC,
        'acceleration': VEC, 'yaw_mode': 'uint8', 'yaw': 'double', 'yaw_rate': 'double',
        'frame': 'uint8',
    },
    'AttitudeSetpoint': {
        'header': HEADER, 'attitude': QUAT, 'thrust': 'double', 'body_rate': VEC,
    },
    'ActuatorCommand': {'header': HEADER, 'motor_thrust': 'double[4]', 'armed': 'boolean'},
    'ControllerStatus': {
        'header': HEADER, 'mode': 'uint8', 'armed': 'boolean', 'failsafe': 'uint8',
        'velocity_error': VEC, 'integrator': VEC, 'saturation': 'uint8',
    },
    'VehicleCommand': {'header': HEADER, 'command': 'uint8'},
    'FsmCommand': {'header': HEADER, 'state': 'uint8', 'source': 'string'},
    'FsmState': {'header': HEADER, 'state': 'uint8', 'name': 'string', 'accepted_from': 'string'},
    'PhoneCommand': {
        'header': HEADER, 'mode': 'uint8', 'velocity': VEC, 'yaw': 'double',
        'yaw_rate': 'double', 'yaw_lock': 'boolean', 'client_id': 'string', 'seq': 'uint32',
    },
    'EscStatus': {
        'header': HEADER, 'current': 'double[4]', 'rpm': 'double[4]', 'voltage': 'double',
    },
    'RcInput': {'header': HEADER, 'channels': 'float[8]', 'valid': 'boolean'},
    'SimTruth': {
        'header': HEADER, 'position': VEC, 'velocity': VEC, 'attitude': QUAT,
        'angular_velocity': VEC, 'wind': VEC, 'velocity_air_body': VEC,
        'gyro_bias': VEC, 'accel_bias': VEC, 'rotor_speed': 'double[4]',
    },
    'LinkStatus': {'header': HEADER, 'link_up': 'boolean'},
    'SimStatus': {
        'header': HEADER, 'mode': 'uint8', 'real_time_factor': 'double', 'at_speed': 'boolean',
        'periods_missed': 'uint64', 'periods_missed_recent': 'uint32', 'unsafe': 'boolean',
    },
}

CONTRACT_CONSTANTS: dict[str, dict[str, int]] = {
    'TrajectorySetpoint': {
        'MODE_POSITION': 1, 'MODE_VELOCITY': 2, 'MODE_POSITION_VELOCITY': 3,
        'YAW_HOLD': 0, 'YAW_ANGLE': 1, 'YAW_RATE': 2,
        'FRAME_WORLD': 0, 'FRAME_HEADING': 1, 'FRAME_BODY': 2,
    },
    'VehicleCommand': {'ARM': 1, 'DISARM': 2, 'KILL': 3},
    'SimStatus': {'MODE_REALTIME': 0, 'MODE_LOCKSTEP': 1},
    'VelocityMeasurement': {'SOURCE_MOCAP': 1, 'SOURCE_GPS': 2, 'SOURCE_DRAG': 3},
    'PhoneCommand': {'MODE_VELOCITY': 1, 'MODE_POSITION': 2, 'MODE_HOVER': 3, 'MODE_LAND': 4},
    'EstimatorState': {'STATUS_UNINITIALIZED': 0, 'STATUS_ALIGNING': 1, 'STATUS_OK': 2,
                       'STATUS_DEGRADED': 3, 'STATUS_FAULT': 4},
    'ControllerStatus': {'MODE_MANUAL': 0, 'MODE_AUTO_VELOCITY': 1, 'MODE_AUTO_POSITION': 2,
                         'FAILSAFE_NONE': 0, 'FAILSAFE_SETPOINT_TIMEOUT': 1,
                         'FAILSAFE_ESTIMATOR_INVALID': 3},
}

FIELD_LINE = re.compile(
    r'^(?P<type>[A-Za-z0-9_/\[\]<=]+)\s+(?P<name>[a-z][a-z0-9_]*)\s*(?P<rest>.*)$')


def message_class(name: str):
    return getattr(importlib.import_module('vaa_msgs.msg'), name)


def test_every_message_file_is_covered_by_the_contract_table():
    assert sorted(p.stem for p in MSG_DIR.glob('*.msg')) == sorted(CONTRACT_FIELDS)


@pytest.mark.parametrize('name', sorted(CONTRACT_FIELDS))
def test_message_has_the_contract_fields_with_their_types(name):
    fields = message_class(name).get_fields_and_field_types()
    missing = {f: t for f, t in CONTRACT_FIELDS[name].items() if fields.get(f) != t}
    assert not missing, f'{name}: missing or mistyped {missing}; has {fields}'


@pytest.mark.parametrize('name', sorted(CONTRACT_CONSTANTS))
def test_message_has_the_contract_constants(name):
    cls = message_class(name)
    values = {c: getattr(cls, c, None) for c in CONTRACT_CONSTANTS[name]}
    assert values == CONTRACT_CONSTANTS[name]


@pytest.mark.parametrize('path', sorted(MSG_DIR.glob('*.msg')), ids=lambda p: p.stem)
def test_message_file_names_its_frames_and_comments_every_field(path):
    lines = path.read_text(encoding='utf-8').splitlines()
    assert lines[0].startswith('#'), f'{path.name} must open with a comment'
    header_text = '\n'.join(line for line in lines if line.startswith('#'))
    assert re.search(r'NED|FRD|No frames', header_text), f'{path.name} must name its frames'
    undocumented = []
    for line in lines:
        match = FIELD_LINE.match(line.strip())
        if not match or match['type'] == 'std_msgs/Header':
            continue
        if '#' not in match['rest']:
            undocumented.append(match['name'])
    assert not undocumented, f'{path.name}: fields without a units/meaning comment: {undocumented}'


def test_a_setpoint_typed_without_a_mode_reads_as_not_set():
    setpoint = message_class('TrajectorySetpoint')()
    assert setpoint.mode == setpoint.MODE_NOT_SET == 0
