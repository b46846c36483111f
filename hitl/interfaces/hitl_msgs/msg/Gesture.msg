# A recognised hand gesture (event stream: never dropped; one gesture yields one event).
# pose is one of the Myo's poses below (myohw_pose_t names).
string REST=rest
string FIST=fist
string WAVE_IN=wave_in
string WAVE_OUT=wave_out
string FINGERS_SPREAD=fingers_spread
string DOUBLE_TAP=double_tap
std_msgs/Header header
string pose
# Classifier confidence, 0..1 (1 for the Myo's onboard classifier, which reports none).
float64 confidence
