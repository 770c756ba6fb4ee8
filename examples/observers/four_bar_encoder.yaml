# The observer benchmark's four-bar with a crank encoder (docs/observers.md):
#   build/bin/twinctl observer-session examples/models/four_bar.yaml \
#       --observer examples/observers/four_bar_encoder.yaml --duration 10 --out /tmp/four_bar
#   build/bin/twinctl estimate --model examples/models/four_bar.yaml \
#       --set 'gravity=[0, -8.81]' --set 'coordinates.theta1.initial=pi/3 + pi/16' \
#       --session /tmp/four_bar/session.yaml --observer examples/observers/four_bar_encoder.yaml \
#       --out /tmp/four_bar/estimate.csv
format: twin-observer/1
description: four-bar, one crank encoder of sigma 1 deg, every 5 ms
filter:
  kind: errorekf
  dt: 0.005
  acceleration_psd: 0.1      # mean NIS per measurement nearest 1 on this scenario
initial_sigma: {position: pi/16, velocity: 0.1}
sensors:
  crank: {channel: encoder.theta1, kind: encoder, coordinate: theta1, sigma: 1*deg}
truth:
  theta1: {position: truth.theta1, velocity: truth.theta1.rate}
