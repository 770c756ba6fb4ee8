# twin-monitor config for the twin pipeline benchmark (tests/bench/twin_pipeline.sh
# --monitor): the by-wire car's synthetic session. Comfort on the chassis IMU's three
# accelerations at 1 kHz (weighted as a floor's: Wd horizontally, Wk vertically, k = 1;
# the IMU sits at the chassis's reference point, not at a seat), and the twin's yaw rate
# validated against the gyroscope's.
version: 1
publish_period_s: 1.0
idle_timeout_s: 30
assessment: comfort
channels:
  - {name: imu.ax, weighting: Wd, k: 1.0}
  - {name: imu.ay, weighting: Wd, k: 1.0}
  - {name: imu.az, weighting: Wk, k: 1.0}
pairs:
  - {measured: imu.gz, model: "state:yaw_rate", normaliser: range}
