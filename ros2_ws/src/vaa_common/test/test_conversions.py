"""ROS message helpers keep the (x, y, z, w) <-> (w, x, y, z) order straight."""

import numpy as np
from geometry_msgs.msg import Quaternion, Vector3

from vaa_common.conversions import np_to_quaternion, np_to_vector3, quaternion_to_np, vector3_to_np


def test_quaternion_message_fields_map_to_scalar_first_numpy():
    q = quaternion_to_np(Quaternion(x=0.1, y=0.2, z=0.3, w=0.9))
    np.testing.assert_allclose(q, [0.9, 0.1, 0.2, 0.3])


def test_numpy_quaternion_becomes_a_normalised_message_with_non_negative_w():
    msg = np_to_quaternion(np.array([-2.0, 0.0, 0.0, 0.0]))
    assert (msg.w, msg.x, msg.y, msg.z) == (1.0, 0.0, 0.0, 0.0)


def test_vector_round_trip_keeps_components():
    v = vector3_to_np(np_to_vector3(np.array([1.5, -2.0, 3.25])))
    np.testing.assert_allclose(v, [1.5, -2.0, 3.25])
    assert isinstance(np_to_vector3(v), Vector3)
