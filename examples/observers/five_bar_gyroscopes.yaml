# The observer benchmark's five-bar with two crank gyroscopes (docs/observers.md); run as
# five_bar_encoders.yaml says.
format: twin-observer/1
description: five-bar, two crank gyroscopes of sigma 9.839e-4 rad/s, every 5 ms
filter:
  kind: errorekf
  dt: 0.005
  acceleration_psd: 1.0
initial_sigma: {position: pi/16, velocity: 0.1}
sensors:
  crank_a: {channel: gyro.crank_a, kind: gyroscope, body: crank_a, sigma: 9.839e-4}
  crank_b: {channel: gyro.crank_b, kind: gyroscope, body: crank_b, sigma: 9.839e-4}
truth:
  theta1: {position: truth.theta1, velocity: truth.theta1.rate}
  theta2: {position: truth.theta2, velocity: truth.theta2.rate}
