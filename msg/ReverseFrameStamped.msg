# One reverse-socket frame with its time: as the driver sent it (sent_frames) or the fake robot read it
# (received_frames).
Header header
# Field 7: the control mode (see ControlModeState for the values).
int32 mode
string mode_name
# Field 0: the robot's timeout for its next read, in ms (0 = blocking).
int32 read_timeout_ms
# Fields 1-6 exactly as sent (integers, value * 1000000 for motion modes).
int32[6] fields
# Fields 1-6 divided by 1000000: joint values, twist or pose in SI units for the motion modes.
float64[6] values
