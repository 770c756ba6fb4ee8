# The kick-scooter (twin/models/scooter.yaml) over its seven-step track, observed through
# the seed study's accelerometers (handlebar, footrest, fork), a frame gyroscope and a
# front wheel-speed sensor (docs/observers.md, "Vehicles"):
#   build/bin/twinctl observer-session twin/models/scooter.yaml \
#       --observer examples/observers/scooter_imu_wheel.yaml --duration 6 --out /tmp/scooter
#   build/bin/twinctl estimate --model twin/models/scooter.yaml --set bodies.frame_and_rider.mass=14+70 \
#       --set forces.front_tyre.stiffness=111e3 --set 'forces.rear_tyres.stiffness=2*70e3' \
#       --session /tmp/scooter/session.yaml --observer examples/observers/scooter_imu_wheel.yaml \
#       --out /tmp/scooter/estimate.csv
# The filter's model has a 70 kg rider (the truth's weighs 80 kg) and tyres 20 % softer.
# (6 s: the track ends at x = 12 m, where the front wheel is after 6.5 s.)
format: twin-observer/1
description: scooter, accelerometers on handlebar, footrest and fork, frame gyroscope every step (2 kHz), front wheel speed at 100 Hz
filter:
  kind: errorekf
  dt: 0.0005                 # s
  transition: tangent        # F from the tyres' stiffness and damping
  # (unit/s^2)^2 s: the frame's height, pitch and the front wheel's spin move fast over the
  # steps; the distance along the track (R.x), which no sensor reads, must not wander
  # (the road's steps are at fixed x).
  acceleration_psd: {default: 100, R.x: 0.01}
  # The state: the rear axle, the frame's pitch and the front wheel's spin.
  independent: [R.x, R.y, pitch, theta_f]
# The pitch and the spin as angle coordinates, which the model file does without (its 16
# coordinates keep the engine's fixed-size dense solver, docs/performance.md): a rim
# point's coordinate, the model's choice, is singular after a quarter turn.
model_changes:
  - "coordinates.pitch={type: angle, from: x, to: [R, St]}"
  - "coordinates.theta_f={type: angle, from: x, to: [F, Fr]}"
initial_sigma: {position: 0.001, velocity: 0.05}
chassis: frame_and_rider
sensors:
  # Vertical accelerometers where the seed study had them (sites and directions in the
  # model file's reference configuration: x forward, y up).
  handlebar: {channel: acc.handlebar, kind: accelerometer, body: frame_and_rider, site: [0.80 - 0.95*sin(15*deg), 0.1 + 0.95*cos(15*deg)],
              direction: [0, 1], sigma: 0.05, gravity: [0, -9.81]}
  footrest: {channel: acc.footrest, kind: accelerometer, body: frame_and_rider, site: [0.40, 0.14], direction: [0, 1], sigma: 0.05,
             gravity: [0, -9.81]}
  fork: {channel: acc.fork, kind: accelerometer, body: fork, site: [0.80, 0.1], direction: [0, 1], sigma: 0.05, gravity: [0, -9.81]}
  pitch: {channel: gyro.frame, kind: gyroscope, body: frame_and_rider, sigma: 0.002}
  front_wheel: {channel: wheel.front, kind: wheel_speed, body: front_wheel, relative_to: fork, sigma: 0.05, rate: 100}
