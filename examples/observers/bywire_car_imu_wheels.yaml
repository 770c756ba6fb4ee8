# The by-wire car (twin/models/bywire_car.yaml) observed through a chassis IMU and four
# wheel-speed sensors, driven by its by-wire commands (docs/observers.md, "Vehicles"):
#   build/bin/twinctl observer-session twin/models/bywire_car.yaml \
#       --observer examples/observers/bywire_car_imu_wheels.yaml \
#       --inputs twin/models/inputs/bywire_car_jturn.csv --duration 14 --out /tmp/car
#   build/bin/twinctl estimate --model twin/models/bywire_car.yaml --set bodies.chassis.mass=913 \
#       --session /tmp/car/session.yaml --observer examples/observers/bywire_car_imu_wheels.yaml \
#       --out /tmp/car/estimate.csv
# The filter's model carries 10 % more sprung mass than the truth (a passenger the model
# does not know of).
format: twin-observer/1
description: by-wire car, chassis IMU at 1 kHz (3 accelerometers, 3 gyroscopes), wheel speeds at 100 Hz
filter:
  kind: errorekf
  dt: 0.001                  # s
  # Plant noise, (unit/s^2)^2 s: mean NIS per measurement nearest 1 on this session
  # (0.97; docs/observers.md). The attitude components wander far less than the cog.
  acceleration_psd: {default: 1, ux.y: 1e-4, ux.z: 1e-4, uy.z: 1e-4}
  # No gate: gating these IMU readings while the filter is still off (the first second,
  # the model 10 % heavy) rejected the readings that would have pulled it back, and it
  # diverged (psd 0.1 to 1: thousands gated, forward speed off by 7 to 15 m/s).
  transition: tangent        # F from the tires' and suspension's stiffness and damping
  transition_interval: 0.005  # s: F taken again every 5 steps (flat road: the tires stay in contact)
  # The state: the chassis's position and attitude (its cog point O, and ux.y ~ yaw,
  # ux.z ~ pitch, uy.z ~ roll), the spring lengths, the wheel spins. (The model's own
  # choice, by QR of the constraint Jacobian, picks wheel-centre and ball-joint
  # components, in which a random walk of the chassis is no constant-velocity motion.)
  independent: [O.x, O.y, O.z, ux.y, ux.z, uy.z, spring_len_fl, spring_len_fr, spring_len_rl, spring_len_rr,
                theta_fl, theta_fr, theta_rl, theta_rr]
initial_sigma: {position: 0.01, velocity: 0.1}
chassis: chassis
# twin/state at 100 Hz of source time, not at each of the IMU's 1 kHz updates: the car's
# motions (body modes of 1 to 2 Hz, wheel hop near 12 Hz) are all below its 50 Hz Nyquist
# rate; a state is 6 kB; twin/innovation and --out still carry every update.
outputs: {state_rate: 100}
inputs:                      # by-wire channels of the session -> model inputs
  steer: {channel: bywire.steer}
  throttle: {channel: bywire.throttle}
  brake: {channel: bywire.brake}
  speed: {channel: bywire.speed}
sensors:
  # A MEMS IMU at the chassis reference point O (the car's design cog), chassis axes.
  imu_ax: {channel: imu.ax, kind: accelerometer, body: chassis, axis: 0, sigma: 0.05, gravity: [0, 0, -9.81]}
  imu_ay: {channel: imu.ay, kind: accelerometer, body: chassis, axis: 1, sigma: 0.05, gravity: [0, 0, -9.81]}
  imu_az: {channel: imu.az, kind: accelerometer, body: chassis, axis: 2, sigma: 0.05, gravity: [0, 0, -9.81]}
  imu_gx: {channel: imu.gx, kind: gyroscope, body: chassis, axis: 0, sigma: 0.002}
  imu_gy: {channel: imu.gy, kind: gyroscope, body: chassis, axis: 1, sigma: 0.002}
  imu_gz: {channel: imu.gz, kind: gyroscope, body: chassis, axis: 2, sigma: 0.002}
  # ABS wheel-speed sensors: the spin of each wheel relative to its knuckle.
  wheel_fl: {channel: wheel.fl, kind: wheel_speed, coordinate: theta_fl, sigma: 0.05, rate: 100}
  wheel_fr: {channel: wheel.fr, kind: wheel_speed, coordinate: theta_fr, sigma: 0.05, rate: 100}
  wheel_rl: {channel: wheel.rl, kind: wheel_speed, coordinate: theta_rl, sigma: 0.05, rate: 100}
  wheel_rr: {channel: wheel.rr, kind: wheel_speed, coordinate: theta_rr, sigma: 0.05, rate: 100}
