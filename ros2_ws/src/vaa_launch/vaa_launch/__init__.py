"""The plain-Python launcher of a node graph: the package behind ``scripts/launch.py``.

No ``ros2 launch`` is installed in the pip environment, so this package starts a
graph described by a YAML file (docs/LAUNCH.md has the format). One module per step:

* :mod:`vaa_launch.errors`: :class:`~vaa_launch.errors.GraphError`, exit codes, YAML loading;
* :mod:`vaa_launch.schema`: the graph file, validated into a ``Graph`` of ``NodeSpec``;
* :mod:`vaa_launch.ament`: ``$(find-pkg-share)``, ``$(env)`` and executable lookup;
* :mod:`vaa_launch.params`: parameter values and parameter-file sections for rcl;
* :mod:`vaa_launch.plan`: the processes to start and their command lines (``--dry-run``);
* :mod:`vaa_launch.supervise`: start, multiplex output, restart, stop (SIGINT, SIGTERM, SIGKILL);
* :mod:`vaa_launch.cli`: the options of ``scripts/launch.py``;
* :mod:`vaa_launch.ros_container`: several nodes in one process (a process group).

Everything but ``ros_container`` is pure (stdlib and PyYAML): the parsing and planning
are unit tested without ROS, the supervision by tests that start real processes.
"""
