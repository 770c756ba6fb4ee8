# twin-monitor config for the 1/10 car's sessions (tests/data/f1tenth) with its twin
# (twin-observer, examples/observers/f1tenth_imu.yaml) on the same domain: the twin's
# forward speed against the particle filter's odometry, which the twin does not read.
# (Comfort: the VESC IMU samples at 30 Hz, below the 390 Hz that ISO 2631-1's weightings
# need; the monitor refuses those channels and says why.)
version: 1
publish_period_s: 1.0
idle_timeout_s: 30
assessment: comfort
all_accelerations: true
pairs:
  - {measured: pfodom.vel.x, model: "state:forward_velocity", normaliser: range}
