# The force/torque handle's push switch (event stream: never dropped).
# clamped: the wearable part is clamped to the robot's mounting part (conjoined mode may start);
# false at release: the handle's pose/twist commands stop at once.
std_msgs/Header header
bool clamped
