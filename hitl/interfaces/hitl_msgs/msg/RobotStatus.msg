# Health of the robot process, published with the robot state (100 Hz).
std_msgs/Header header
string mode
# Simulation time (s) of the robot's clock.
float64 sim_time
# Control-loop rate achieved (Hz) over the last second of the robot's clock.
float64 loop_rate_hz
uint64 ticks
uint64 overruns
# ok | hold (watchdog fired) | no_operator
string watchdog
# Messages rejected at the bus boundary, per reason (parallel arrays).
string[] reject_reasons
uint64[] reject_counts
# Stiffness eigenvalues clipped into the configured bounds (count of commands).
uint64 stiffness_clipped
# Commands accepted since start.
uint64 accepted
