"""ROS message <-> numpy helpers shared by every node (the ROS side of frames).

This module and the ``*_node.py`` files are the only places that touch ROS
message objects. Vectors of ``vaa_msgs`` are NED/FRD and are copied as they
are; standard messages (``sensor_msgs``, ``geometry_msgs/PoseStamped``,
``nav_msgs/Odometry``) are ENU/FLU and go through :mod:`vaa_common.frames`.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Quaternion, Vector3

from vaa_common.frames import FloatArray
from vaa_common.rotations import quat_canonical


def vector3_to_np(msg: Vector3) -> FloatArray:
    """Copy a ``geometry_msgs/Vector3`` (or Point) into a numpy 3-vector."""
    return np.array([msg.x, msg.y, msg.z], dtype=np.float64)


def np_to_vector3(v: FloatArray) -> Vector3:
    """Build a ``geometry_msgs/Vector3`` from a numpy 3-vector."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quaternion_to_np(msg: Quaternion) -> FloatArray:
    """ROS ``(x, y, z, w)`` fields -> numpy ``(w, x, y, z)``."""
    return np.array([msg.w, msg.x, msg.y, msg.z], dtype=np.float64)


def np_to_quaternion(q: FloatArray) -> Quaternion:
    """Numpy ``(w, x, y, z)`` -> ROS Quaternion, normalised with ``w >= 0``."""
    u = quat_canonical(q)
    return Quaternion(w=float(u[0]), x=float(u[1]), y=float(u[2]), z=float(u[3]))
