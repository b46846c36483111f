# A user intent from the AR device (devices/ar/PROTOCOL.md): an event, never dropped (FIFO).
# kind is one of the constants below; value depends on it:
#   voice: the keyword the headset recognised ([a-z][a-z0-9_]{0,31});
#   gesture: tap | hold;  presence: lost | present (the headset went silent / came back);
#   gaze, heartbeat: empty.
string VOICE=voice
string GESTURE=gesture
string GAZE=gaze
string PRESENCE=presence
string HEARTBEAT=heartbeat
# stamp: when the AR bridge received it, on the robot's clock (s); frame_id: world.
std_msgs/Header header
string kind
string value
# The named target gazed at or acted on ([A-Za-z0-9_.-]{1,64}), empty for none.
string target
# voice: the recogniser's confidence in [0, 1]; 1 for every other kind.
float64 confidence
# The gaze ray in the robot's world frame when has_ray: origin in m, direction a unit vector.
bool has_ray
geometry_msgs/Point origin
geometry_msgs/Vector3 direction
# The headset's session id and its own sequence number of this intent (end-to-end tracing).
string device
uint64 device_seq
