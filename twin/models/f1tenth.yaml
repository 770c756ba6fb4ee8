# The 1/10-scale car of the bundled real sessions (tests/data/f1tenth), spatial, for the
# twin of those sessions. World axes x forward, y left, z up; the car starts at the origin
# heading +x.
#
# Facts (DESIGN.md): mass 3.3325 kg, yaw inertia 0.0687 kg m^2, wheelbase 0.32 m with 35 %
# of the weight on the front axle (cog 0.208 m behind the front axle, 0.112 m ahead of the
# rear one), cog height 0.075 m, tire circumference 0.319 m (radius 0.0508 m), gear ratio
# 11.85, cornering stiffness about 150 N/rad per axle (twin/models/tires/f1tenth_tmeasy.yaml).
#
# ASSUMED (plausible for the car, not measured):
#   - track 0.24 m front and rear; each wheel 0.04 kg (spin inertia m r^2 / 2); the chassis
#     carries the rest of the mass, its inertia chosen so that the whole car has the yaw
#     inertia above (roll 0.02, pitch 0.05 kg m^2 about its cog: guesses);
#   - no suspension: the chassis rides on the tires' radial springs (10 kN/m, 20 N s/m);
#   - parallel steering (both front wheels at the steer angle; Ackermann would differ by
#     1.6 % of the angle at this track and wheelbase in a 1 m radius turn);
#   - the rear wheels are driven through an open differential by a speed controller (the
#     ESC holding the commanded speed): `forces: drive`, equal torques on both rear wheels
#     from the error of their mean spin rate, gain 0.05 N m s/rad (time constant of the
#     car's speed ~ m r^2 / gain = 0.17 s); the front wheels roll freely.
# By-wire inputs, as the real car's commands: `steer` (rad, the front wheel angle) and
# `speed` (m/s, the ESC's speed set point, as a rear wheel spin of speed / r). Example:
#   twinctl simulate twin/models/f1tenth.yaml --inputs twin/models/inputs/f1tenth_step_steer.csv
#     --duration 4 --out run.csv
# Studies replace them with time functions: --set 'drivers.delta_fl=0.02' etc.
format: twin-model/1
name: f1tenth
description: 1/10-scale car, rigid chassis on four TMeasy tires, steered front wheels, driven rear wheels
dimension: 3
gravity: [0, 0, -9.81]

points:
  O: [0, 0, 0.075]                 # cog
  FL: [0.208, 0.12, 0.0508]        # wheel centres
  FR: [0.208, -0.12, 0.0508]
  RL: [-0.112, 0.12, 0.0508]
  RR: [-0.112, -0.12, 0.0508]

vectors:
  ux: [1, 0, 0]                    # chassis: forward, left, up
  uy: [0, 1, 0]                    #   (uy is also the rear axle)
  uz: [0, 0, 1]
  a_fl: [0, 1, 0]                  # front knuckles: axle (pointing left) and forward
  k_fl: [1, 0, 0]
  a_fr: [0, 1, 0]
  k_fr: [1, 0, 0]

bodies:
  # Whole car: yaw inertia 0.0687 = chassis + 4 x 0.04 x (distance to the cog axis)^2 + 4 x
  # the wheels' own 0.04 x 0.0508^2 / 4.
  chassis:
    type: spatial_body
    points: [O, FL, FR, RL, RR]
    vectors: [ux, uy, uz]
    mass: 3.3325 - 4*0.04
    # The chassis cog such that the whole car's is at O (the wheels sit 0.096 m ahead of
    # it on average and 0.0242 m lower).
    cog: [-4*0.04*(0.208 - 0.112)/2/(3.3325 - 4*0.04), 0, (0.075*3.3325 - 4*0.04*0.0508)/(3.3325 - 4*0.04)]
    inertia: [0.02, 0.05, 0.0687 - 0.04*2*(0.208^2 + 0.12^2) - 0.04*2*(0.112^2 + 0.12^2) - 4*0.04*0.0508^2/4]
  # Front knuckles: massless, sharing the wheel centre and the up axis with the chassis (a
  # kingpin through the wheel centre, no caster, no scrub, with no equation).
  knuckle_fl: {type: spatial_body, points: [FL], vectors: [a_fl, k_fl, uz], mass: 0, cog: [0.208, 0.12, 0.0508], inertia: [0, 0, 0]}
  knuckle_fr: {type: spatial_body, points: [FR], vectors: [a_fr, k_fr, uz], mass: 0, cog: [0.208, -0.12, 0.0508], inertia: [0, 0, 0]}
  # The wheels are rotors (no rim vectors): the rear ones on the chassis's axle uy, the
  # front ones on their knuckles.
  wheel_rl: {type: rotor, carrier: chassis, axis: uy, spin: theta_rl, mass: 0.04, cog: [-0.112, 0.12, 0.0508],
             inertia: [0.04*0.0508^2/4, 0.04*0.0508^2/2, 0.04*0.0508^2/4]}
  wheel_rr: {type: rotor, carrier: chassis, axis: uy, spin: theta_rr, mass: 0.04, cog: [-0.112, -0.12, 0.0508],
             inertia: [0.04*0.0508^2/4, 0.04*0.0508^2/2, 0.04*0.0508^2/4]}
  wheel_fl: {type: rotor, carrier: knuckle_fl, axis: a_fl, spin: theta_fl, mass: 0.04, cog: [0.208, 0.12, 0.0508],
             inertia: [0.04*0.0508^2/4, 0.04*0.0508^2/2, 0.04*0.0508^2/4]}
  wheel_fr: {type: rotor, carrier: knuckle_fr, axis: a_fr, spin: theta_fr, mass: 0.04, cog: [0.208, -0.12, 0.0508],
             inertia: [0.04*0.0508^2/4, 0.04*0.0508^2/2, 0.04*0.0508^2/4]}

coordinates:
  delta_fl: {type: angle, from: uy, to: a_fl, axis: uz, initial: 0}   # steer angles, rad (left +)
  delta_fr: {type: angle, from: uy, to: a_fr, axis: uz, initial: 0}
  # Heading: the angle from world x to the chassis's forward axis about world z (any pitch
  # and roll). One equation that holds for every angle, so an observer whose state is the
  # independent coordinates can carry the heading through the laps' full turns, where a
  # basis-vector component (ux.y = sin yaw) stops being a coordinate at +-90 deg.
  yaw: {type: angle, from: x, to: ux, axis: z}

drivers:
  delta_fl: {type: input, input: steer}
  delta_fr: {type: input, input: steer}

inputs:
  steer: {unit: rad, range: [-0.35, 0.35]}     # front wheel angle (left positive)
  speed: {unit: m/s, range: [-3, 8]}           # speed set point of the ESC

tires:
  tire: {type: tmeasy, file: tires/f1tenth_tmeasy.yaml}

forces:
  drive: {type: speed_control, coordinates: [theta_rl, theta_rr], rate: {type: input, input: speed, scale: 1/0.0508},
          gain: 0.05}
  tire_fl: {type: wheel, centre: FL, axle: a_fl, rotor: wheel_fl, radius: 0.0508, stiffness: 10000, damping: 20, tire: tire}
  tire_fr: {type: wheel, centre: FR, axle: a_fr, rotor: wheel_fr, radius: 0.0508, stiffness: 10000, damping: 20, tire: tire}
  tire_rl: {type: wheel, centre: RL, axle: uy, rotor: wheel_rl, radius: 0.0508, stiffness: 10000, damping: 20, tire: tire}
  tire_rr: {type: wheel, centre: RR, axle: uy, rotor: wheel_rr, radius: 0.0508, stiffness: 10000, damping: 20, tire: tire}

outputs:
  cog: O
  velocity: {point: O, quantity: velocity}
  acceleration: {point: O, quantity: acceleration}
  heading_x: ux.x                  # heading direction (yaw = atan2(heading_y, heading_x))
  heading_y: ux.y
  steer: delta_fl

initial:
  velocities:                      # rolling straight at 2 m/s
    O: [2, 0, 0]
    FL: [2, 0, 0]
    RL: [2, 0, 0]
    RR: [2, 0, 0]
    theta_rl: 2/0.0508
    theta_rr: 2/0.0508
    theta_fl: 2/0.0508
    theta_fr: 2/0.0508

solver:
  formulation: ali3p
  dt: 1e-3
  # Modified Newton (one factorization per step mostly: 1.9 iterations per step, 474 k
  # instructions; full Newton 744 k). With rim vectors the wheels' spin at 40 rad/s turned
  # the leading matrix within a step and it needed full Newton, 7 iterations.
