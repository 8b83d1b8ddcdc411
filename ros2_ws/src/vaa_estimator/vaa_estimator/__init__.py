"""Vehicle state estimation (Bangura et al. 2015, Sec. 3).

Will hold the ``av_estimator`` node (two coupled nonlinear complementary
filters: body frame, eqs. 6-8, and inertial frame, eqs. 9-11) and the
``mc_quat_pos_control`` node (velocity from motion capture or GPS).
"""
