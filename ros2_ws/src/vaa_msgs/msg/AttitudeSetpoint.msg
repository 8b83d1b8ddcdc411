# Output of the velocity loop, input of the attitude loop of
# mc_att_vel_controller (Sec. 4, Remark 1). Published so it can be observed.
#
# Frames: attitude rotates body FRD -> world NED (q_d, with w >= 0);
# body_rate is in the desired body frame FRD.

std_msgs/Header header
geometry_msgs/Quaternion attitude   # [-] q_d, FRD->NED, w >= 0
float64 thrust                      # [N] collective thrust T_d along -z of FRD (>= 0)
geometry_msgs/Vector3 body_rate     # [rad/s] FRD angular-rate feed-forward
