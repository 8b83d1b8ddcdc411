"""Shared pieces of the VAA stack: frame conversions, ROS message helpers, QoS.

Conventions used everywhere in the project (docs/FRAMES.md):

* Internal math: world {A} = NED, body {B} = FRD (the paper and PX4).
* Standard ROS messages: REP 103, world ``map`` = ENU, body ``base_link`` = FLU.
* numpy quaternions are ``(w, x, y, z)`` (the transforms3d order); ROS
  ``geometry_msgs/Quaternion`` fields are ``(x, y, z, w)``. Only
  :mod:`vaa_common.conversions` touches both.
"""
