# Defaults for e-Series robots (500 Hz control, 2 ms step).
step_time_ms: 2
control_rate: 500.0
robot_receive_timeout_ms: 20
keepalive_timeout_ms: 200
command_timeout_ms: 100
servoj_gain: 2000.0
servoj_lookahead_time: 0.03
