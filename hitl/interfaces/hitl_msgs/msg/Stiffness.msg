# Cartesian stiffness at the end-effector (thesis Eq. 2.19, K_d), in header.frame_id (world).
# 6x6, row-major, order (x, y, z, rx, ry, rz).
# Units: translational block N/m, rotational block Nm/rad, coupling blocks N/rad and Nm/m.
# Must be symmetric positive definite; eigenvalues beyond the robot's bounds are clipped.
std_msgs/Header header
float64[36] stiffness
