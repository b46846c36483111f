# A control-mode event (never dropped). mode is one of the constants below.
string IDLE=idle
string LOCOMOTION=locomotion
string MANIPULATION=manipulation
string HOLD=hold
std_msgs/Header header
string mode
# Free text: why the mode was requested or entered (gesture, watchdog, operator...).
string reason
