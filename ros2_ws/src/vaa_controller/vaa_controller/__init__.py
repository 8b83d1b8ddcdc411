"""Flight control (Bangura et al. 2015, Sec. 4).

Will hold the ``mc_att_vel_controller`` node: the Lyapunov velocity
controller with anti-windup (eqs. 13-20), the quaternion attitude
controller, the X mixer, manual/auto modes and failsafes.
"""
