# Lockstep acknowledgement: the source has published every input stamped up to header.stamp
# (simulation time of the robot's clock).
std_msgs/Header header
string source
