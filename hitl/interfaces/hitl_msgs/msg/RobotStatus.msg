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
# --- safety layer (robot_side/safety.py, robot_side/limits.py; see robot_side/SAFETY.md) ---
# watchdog above: ok | hold (a setpoint stream timed out) | no_operator (a commanding node's
# liveliness was lost) | requested (hold asked for by a mode event).
# Why the robot last went to hold: "timeout:<stream>", "operator_lost:<node>", "operator: ...".
string watchdog_reason
# Robot clock (s): start of the current hold (-1 when not holding); last accepted setpoint (-1: none).
float64 hold_since
float64 last_command_time
# Base command's linear speed (m/s) when the current hold began (-1 when not holding); the hold
# ramps it to 0 at the base's a_max.
float64 hold_base_speed
# Holds entered and left since start.
uint64 watchdog_trips
uint64 watchdog_resumes
# Nodes whose liveliness token went away and has not come back.
string[] nodes_lost
# Real-time loop (s of wall time): ticks that ended after the next deadline (since start), the
# longest tick and the largest start lateness since the last status.
uint64 deadline_misses
float64 tick_max
float64 lateness_max
# Output limits now: measured EE speed of the task's joints and the mode's limit (m/s), the task
# Jacobian's condition number, the singularity speed scale (0..1), arm joints inside the
# joint-limit margin; base commands limited (count since start).
float64 ee_speed
float64 ee_speed_limit
float64 condition_number
float64 singularity_scale
uint32 joint_limits_active
uint64 base_limited
# Controller inputs refused (non-finite) and ticks whose torque was held, since start.
uint64 controller_rejected
# The last rejection's reason and detail (empty if none).
string last_rejection
