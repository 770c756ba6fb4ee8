# The observer benchmark's five-bar with two crank encoders (docs/observers.md):
#   build/bin/twinctl observer-session examples/models/five_bar.yaml \
#       --observer examples/observers/five_bar_encoders.yaml --duration 10 --out /tmp/five_bar
#   build/bin/twinctl estimate --model examples/models/five_bar.yaml \
#       --set 'gravity=[0, -8.81]' --set 'coordinates.theta1.initial=pi/16' \
#       --set 'coordinates.theta2.initial=pi + pi/16' \
#       --session /tmp/five_bar/session.yaml --observer examples/observers/five_bar_encoders.yaml \
#       --filter errorekf --out /tmp/five_bar/estimate.csv
format: twin-observer/1
description: five-bar, two crank encoders of sigma 1 deg, every 5 ms
filter:
  kind: errorekf
  dt: 0.005                  # s
  acceleration_psd: 1.0      # (rad/s^2)^2 s: mean NIS per measurement nearest 1 on this scenario
initial_sigma: {position: pi/16, velocity: 0.1}   # rad, rad/s
sensors:
  crank_a: {channel: encoder.theta1, kind: encoder, coordinate: theta1, sigma: 1*deg}
  crank_b: {channel: encoder.theta2, kind: encoder, coordinate: theta2, sigma: 1*deg}
truth:                       # channels of the synthetic session (twinctl observer-session)
  theta1: {position: truth.theta1, velocity: truth.theta1.rate}
  theta2: {position: truth.theta2, velocity: truth.theta2.rate}
