"""The ``ros2`` command of the pip environment: a subset of ros2cli (docs/ROS2_CLI.md).

``ros2 topic list|info|echo|pub|hz|type|find``, ``ros2 interface show|list|packages|
package|proto``, ``ros2 node list|info``, ``ros2 param list|get|set``, and ``ros2 bag``
(handed to ``vaa_ros2cli.bag``). Run ``python -m vaa_ros2cli --help`` or, with
the environment active, ``ros2 --help``.

Layout: ``__main__`` (argument dispatch), ``parsers`` (the grammar, no ROS import so
``--help`` is fast), pure helpers (``common``, ``values``, ``formatting``, ``rates``,
``interfaces``) and the ROS boundary modules ``ros_*.py``, imported only when a verb runs.
"""
