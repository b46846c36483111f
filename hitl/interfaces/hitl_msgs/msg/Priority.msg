# Arm/base priority of the whole-body controller (an event: never dropped): the weights of
# H = diag(eta_base_x, eta_base_y, eta_base_yaw, eta_arm I_7) in the weighted whole-body inverse
# dynamics (thesis Eqs. A.7-A.10, 3.53), W = H^T M^-1 H. A large weight discourages that joint
# group's torques; all ones is the plain whole-body controller. The robot moves to new weights
# smoothly (over its configured transition time, 0.5 s by default).
string BALANCED=balanced
string ARM=arm
string BASE=base
string PALLET_JACK=pallet_jack
std_msgs/Header header
# A named preset (one of the constants above), or empty for the explicit weights below. A
# preset's own weights are used and the fields below are ignored (they must still be finite).
string preset
# Explicit weights (dimensionless, each in [0.1, 10]) when preset is empty.
float64 eta_base_x
float64 eta_base_y
float64 eta_base_yaw
float64 eta_arm
