# The 1/10-scale car's model alone, driven by the session's commands: the open loop that
# f1tenth_imu.yaml corrects (docs/f1tenth_twin.md). Its one sensor is the yaw-rate gyroscope
# with a sigma of 1000 rad/s, so that the readings pass through (innovations, NIS) and move
# nothing: the estimate is the model's own run.
#   build/bin/twinctl estimate --model twin/models/f1tenth.yaml --session tests/data/f1tenth/DS1.yaml \
#       --observer examples/observers/f1tenth_commands_only.yaml --out /tmp/f1/DS1_commands_only.csv
# The particle filter's odometry and pose (pfodom.*, pf.*) are the reference.
format: twin-observer/1
description: 1/10-scale car driven by its steering and ESC speed commands, no correction (the open loop)
filter:
  kind: errorekf
  dt: 0.002                  # s
  # Plant noise, (unit/s^2)^2 s. The chassis's translation and heading follow the tires
  # (0.3: at 1 to 10 the IMU's vibration let the forward speed wander, DS1 speed RMSE 0.74
  # -> 0.83 m/s, and with the odometry the chassis slid off its wheels); the height and
  # attitude ride on the tires' springs (0.01); the wheel spins follow the ESC loosely.
  acceleration_psd: {default: 0.3, O.z: 0.01, ux.z: 0.01, uy.z: 0.01, theta_fl: 100, theta_fr: 100, theta_rl: 100, theta_rr: 100}
  transition: tangent
  transition_interval: 0.01  # s
  settle: 1.0                # s: the model rolls at the first commands and settles on its tires first
  # The state: the cog O, the heading yaw (an angle through the laps' full turns), pitch
  # (ux.z) and roll (uy.z), the four wheel spins.
  independent: [O.x, O.y, O.z, yaw, ux.z, uy.z, theta_fl, theta_fr, theta_rl, theta_rr]
initial_sigma: {position: 0.001, velocity: 0.5}
chassis: chassis
inputs:                      # the sessions' by-wire commands (roles steering_angle, speed_command)
  steer: {channel: cmd.steer}
  speed: {channel: cmd.speed}
sensors:
  imu_gz: {channel: imu.gyro.z, kind: gyroscope, body: chassis, direction: [0, 0, 1], sigma: 1000}
