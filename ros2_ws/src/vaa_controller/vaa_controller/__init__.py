"""Flight control (Bangura et al. 2015, Sec. 4).

Pure cores so far (issue 5 in progress): ``velocity_controller`` (the
Lyapunov velocity controller with the anti-windup integrator, eqs. 13-20),
``desired_attitude`` (Remark 1), ``attitude_controller`` (quaternion
attitude control with a PI on yaw rate) and ``mixer`` (X mixer with
saturation priorities). The ``mc_att_vel_controller`` node, modes and
failsafes come with the rest of issue 5.
"""
