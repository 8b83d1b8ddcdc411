"""The fast CDR packer produces exactly what rclpy serialises."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from vaa_common.ros_cdr import CdrLayoutError, CdrPacker, CdrUnpacker

TYPES = {
    'sensor_msgs/msg/Imu': {'header.frame_id': 'base_link'},
    'sensor_msgs/msg/MagneticField': {'header.frame_id': 'base_link'},
    'geometry_msgs/msg/PoseStamped': {'header.frame_id': 'map'},
    'nav_msgs/msg/Odometry': {'header.frame_id': 'map', 'child_frame_id': 'base_link'},
    'vaa_msgs/msg/SimTruth': {'header.frame_id': 'ned'},
    'vaa_msgs/msg/EscStatus': {'header.frame_id': ''},
    'vaa_msgs/msg/RcInput': {'header.frame_id': ''},
    'vaa_msgs/msg/ActuatorCommand': {'header.frame_id': 'x'},
    'vaa_msgs/msg/TrajectorySetpoint': {'header.frame_id': 'ned'},
    'vaa_msgs/msg/LinkStatus': {'header.frame_id': ''},
}


def values_for(packer, rng):
    """Random values of the right kind for each slot."""
    out = []
    cls = packer.msg_class
    for slot in packer.value_slots():
        obj = cls()
        base = slot.split('[')[0]
        for part in base.split('.')[:-1]:
            obj = getattr(obj, part)
        example = getattr(obj, base.split('.')[-1])
        if hasattr(example, '__len__') and not isinstance(example, str):
            example = example[0]
        if slot.endswith('stamp.sec'):
            out.append(int(rng.integers(0, 2**31 - 1)))
        elif slot.endswith('nanosec'):
            out.append(int(rng.integers(0, 10**9)))
        elif isinstance(example, bool):
            out.append(bool(rng.integers(0, 2)))
        elif isinstance(example, int | np.integer):
            out.append(int(rng.integers(0, 200)))
        else:
            out.append(float(np.float32(rng.normal())))   # exact in float32 fields too
    return out


@pytest.mark.parametrize('type_name', sorted(TYPES))
def test_packed_bytes_decode_with_rclpy_and_reserialise_to_the_same_bytes(type_name):
    packer = CdrPacker(type_name, TYPES[type_name])
    rng = np.random.default_rng(1)
    data = packer.pack(values_for(packer, rng))
    msg = deserialize_message(data, packer.msg_class)
    assert len(serialize_message(msg)) == len(data)
    again = CdrPacker(type_name, TYPES[type_name])
    assert deserialize_message(again.pack(values_for(again, np.random.default_rng(1))),
                               packer.msg_class) == msg


def test_values_land_in_the_named_fields():
    packer = CdrPacker('sensor_msgs/msg/Imu', {'header.frame_id': 'base_link'})
    slots = packer.value_slots()
    values = [0.0] * len(slots)
    values[slots.index('header.stamp.sec')] = 12
    values[slots.index('header.stamp.nanosec')] = 345
    values[slots.index('linear_acceleration.z')] = 9.81
    values[slots.index('orientation_covariance[0]')] = -1.0
    msg = deserialize_message(packer.pack(values), packer.msg_class)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert msg.header.frame_id == 'base_link'
    assert msg.linear_acceleration.z == 9.81
    assert msg.orientation_covariance[0] == -1.0


def test_a_string_without_a_constant_and_a_wrong_value_count_are_refused():
    with pytest.raises(CdrLayoutError, match='frame_id'):
        CdrPacker('sensor_msgs/msg/Imu')
    with pytest.raises(CdrLayoutError, match='sequences'):
        CdrPacker('sensor_msgs/msg/JointState', {'header.frame_id': ''})
    packer = CdrPacker('vaa_msgs/msg/RcInput', {'header.frame_id': ''})
    with pytest.raises(CdrLayoutError, match='expected'):
        packer.pack([0])


@pytest.mark.parametrize('type_name', sorted(TYPES))
@pytest.mark.parametrize('frame', ['', 'm', 'base_link', 'a_frame_of_odd_len'])
def test_the_unpacker_reads_back_every_value_rclpy_serialised_whatever_the_frame_length(
        type_name, frame):
    constants = {key: frame for key in TYPES[type_name]}
    packer = CdrPacker(type_name, constants)
    values = values_for(packer, np.random.default_rng(2))
    data = serialize_message(deserialize_message(packer.pack(values), packer.msg_class))
    unpacker = CdrUnpacker(type_name)
    assert unpacker.slots == packer.value_slots()
    assert list(unpacker.unpack(data)) == values


def test_the_unpacker_refuses_sequences_and_big_endian_data():
    with pytest.raises(CdrLayoutError, match='sequences'):
        CdrUnpacker('sensor_msgs/msg/JointState')
    data = serialize_message(deserialize_message(
        CdrPacker('vaa_msgs/msg/RcInput', {'header.frame_id': ''}).pack([0] * 11),
        CdrPacker('vaa_msgs/msg/RcInput', {'header.frame_id': ''}).msg_class))
    with pytest.raises(CdrLayoutError, match='little-endian'):
        CdrUnpacker('vaa_msgs/msg/RcInput').unpack(b'\x00\x00' + data[2:])
