# f1tenth_imu.yaml with the ESC's speed odometry (the rear wheels' mean spin times the tire
# radius, as the car stack computes it from the motor's electrical speed) (docs/f1tenth_twin.md):
#   build/bin/twinctl estimate --model twin/models/f1tenth.yaml --session tests/data/f1tenth/DS1.yaml \
#       --observer examples/observers/f1tenth_imu_odometry.yaml --out /tmp/f1/DS1_imu_odometry.csv
# The particle filter's odometry and pose (pfodom.*, pf.*) are the reference: no sensor
# here reads them. The odometry is the same signal as pfodom.vel.x (the particle filter passes
# it through), so the forward speed of this twin is not an independent check: f1tenth_imu.yaml is.
format: twin-observer/1
description: 1/10-scale car, ESC speed odometry (30 Hz), VESC IMU (yaw rate, forward and lateral acceleration, 30 Hz), steering and ESC speed commands
filter:
  kind: errorekf
  dt: 0.001                  # s (at 2 ms a prediction of DS2 stalled at 150 s, Newton 2.6e-9 short of its tolerance, and 649 failed after it)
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
  # The IMU, taken at the cog (its mounting point on the car is not known), chassis axes
  # (the manifest turns the chip's axes into the chassis's). The chassis's basis is its
  # point differences (FL - O, ...), so axes are given as directions of the model file.
  # Roll and pitch rates and the vertical acceleration are left out: on this car without
  # suspension they are the chassis's vibration (15 deg/s and 0.36 g r.m.s.), which the
  # model does not carry. Sigmas: the readings' scatter
  # on a driving car (vibration, not the chip's noise floor).
  imu_ax: {channel: imu.accel.x, kind: accelerometer, body: chassis, site: [0, 0, 0.075], direction: [1, 0, 0], sigma: 3.0, gravity: [0, 0, -9.81]}
  imu_ay: {channel: imu.accel.y, kind: accelerometer, body: chassis, site: [0, 0, 0.075], direction: [0, 1, 0], sigma: 3.0, gravity: [0, 0, -9.81]}
  imu_gz: {channel: imu.gyro.z, kind: gyroscope, body: chassis, direction: [0, 0, 1], sigma: 0.05}
  # The ESC's speed: the motor's speed through the gear is the rear wheels' mean spin (an
  # open differential); the car stack reports it as m/s with the tire radius.
  odometry: {channel: odom.vel.x, kind: odometer, coordinates: [theta_rl, theta_rr], radius: 0.0508, sigma: 0.5}
