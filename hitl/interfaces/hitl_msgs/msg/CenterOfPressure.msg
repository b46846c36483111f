# Operator centre of pressure and locomotion virtual torque (thesis Eq. 4.3), ground frame.
std_msgs/Header header
# Whole-body centre of mass (m), ground frame, Z up.
geometry_msgs/Point com
# Estimated CoP on the ground (m): x, y.
float64[2] cop
# Dead-zone displacement Delta C_P (m): x, y.
float64[2] delta_cop
# Support polygon area (m^2).
float64 support_area
# Virtual torque tau_v^vir (N) in the robot base frame: x, y.
float64[2] tau_v
