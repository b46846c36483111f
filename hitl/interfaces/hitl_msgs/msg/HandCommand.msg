# Closure of the one-actuator hand's single synergy: 0 open, 1 closed (dimensionless).
std_msgs/Header header
float64 closure
