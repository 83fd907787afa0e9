# How far one joint may be from its setpoint. 0: the server's default applies; -1: no limit, even where the server
# has a default; any other value: the limit. Same fields (hence the same md5sum) as control_msgs/JointTolerance.
string name
# rad (revolute joint) or m (prismatic joint)
float64 position
# rad/s or m/s
float64 velocity
# rad/s^2 or m/s^2
float64 acceleration
