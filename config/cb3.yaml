# Defaults for CB3 robots (125 Hz control, 8 ms step).
step_time_ms: 8
control_rate: 125.0
robot_receive_timeout_ms: 40
keepalive_timeout_ms: 200
command_timeout_ms: 100
servoj_gain: 2000.0
servoj_lookahead_time: 0.03
