# The by-wire car: a small steer-, throttle- and brake-by-wire prototype, 14 DOF (chassis 6,
# four suspensions, four wheel spins), in natural coordinates. World axes x forward, y
# left, z up, the ground at z = 0; the car starts at rest over the origin heading +x.
#
# Structure (docs/vehicle-models.md):
#   - chassis: one spatial body (its cog point O and three unit vectors);
#   - front: double wishbone per side. The knuckle (upright) is a body; each wishbone is
#     two massless links from its ball joint to its two inboard pivots on the chassis (an
#     A-arm's kinematics, its mass counted in the knuckle); the tie rod is a link from the
#     knuckle's steering arm to the rack end, which slides along the chassis's y axis by
#     the rack travel (a link with a slide: no rack-end point of its own);
#   - rear: MacPherson per side. The knuckle carries the strut tube: the strut's top mount
#     on the chassis slides on the strut axis; a lower A-arm (two links) and a toe link;
#   - each wheel is a rotor on its knuckle's axle vector (bodies: type rotor): its spin
#     theta_xx is a coordinate with no equation and no rim vector turning with it; the
#     wheel's mass and transverse inertia move with the knuckle, its spin inertia couples
#     to the knuckle's rotation (gyroscopic moments, twin/mbs/rotor.hpp); the brakes and
#     the engine act on theta_xx;
#   - steering kinematically guided by the measured steer angle: the rack travel of each
#     tie rod is driven by rack = -steering_arm * steer, so
#     the road-wheel angles follow from the linkage (parallel steering, a little bump
#     steer);
#   - engine torque from throttle through an automatic gearbox and an open rear
#     differential; brake torques from the brake line pressure (twin/models/powertrain.hpp);
#   - TMeasy tires 155/80 R13 (twin/models/tires/tmeasy_155_80R13.yaml, an engineer's
#     guess, not measured) on the spatial wheel element, tangent-plane contact.
#
# ASSUMED (plausible for a small prototype, not measured):
#   - mass 950 kg with its driver: sprung 830 kg (cog 0.532 m high, 0.0166 m ahead of the
#     whole car's), each corner 30 kg unsprung (wheel 14 kg with spin inertia 0.5 kg m^2,
#     knuckle with brake and half the arms 16 kg); sprung inertia about its cog 230 / 900 /
#     1000 kg m^2 (roll / pitch / yaw);
#   - wheelbase 2.30 m with 55 % of the weight on the front axle (front axle 1.035 m ahead
#     of the cog, rear 1.265 m behind); track 1.30 m; cog 0.50 m high;
#   - hardpoints below (kingpin inclination 5.5 deg, caster 2.8 deg, shorter upper arms
#     for camber gain in bump); springs 20 kN/m front, 18 kN/m rear (ride frequencies
#     about 1.5 Hz), dampers 1300 / 1100 N s/m, preloaded to hold the static corner loads
#     at the design height; no anti-roll bars;
#   - engine 1.0 l, 92 N m peak at 4000 rpm, idle 900 rpm; gears 3.45 / 1.95 / 1.30 / 0.97 /
#     0.78, final drive 4.06, efficiency 0.92; up at 5500 rpm, down at 2000 rpm; rear drive;
#   - brakes 12 N m/bar front (discs), 6 N m/bar rear, pads holding with 20 kN m/rad.
# By-wire inputs: steer (rad, the mean road-wheel angle the steering actuator sets),
# throttle (0..1), brake (bar), and speed (m/s, for the cruise controller `cruise`, off by
# default: --set forces.cruise.enabled=true --set forces.engine.enabled=false). Example:
#   twinctl simulate twin/models/bywire_car.yaml --inputs twin/models/inputs/bywire_car_launch.csv
#     --duration 8 --out run.csv
format: twin-model/1
name: bywire_car
description: 14-DOF by-wire car, double wishbone front, MacPherson rear, TMeasy 155/80 R13 tires
dimension: 3
gravity: [0, 0, -9.81]

points:
  O: [0, 0, 0.5]                    # the whole car's cog at design height
  C_fl: [1.035, 0.65, 0.275]        # wheel centres (static loaded radius)
  C_fr: [1.035, -0.65, 0.275]
  C_rl: [-1.265, 0.65, 0.277]
  C_rr: [-1.265, -0.65, 0.277]
  L_fl: [1.035, 0.60, 0.14]         # lower ball joints
  L_fr: [1.035, -0.60, 0.14]
  L_rl: [-1.265, 0.60, 0.14]
  L_rr: [-1.265, -0.60, 0.14]

vectors:
  ux: [1, 0, 0]                     # chassis: forward, left, up
  uy: [0, 1, 0]
  uz: [0, 0, 1]
  a_fl: [0, 1, 0]                   # knuckles: axle (pointing left) and forward
  k_fl: [1, 0, 0]
  a_fr: [0, 1, 0]
  k_fr: [1, 0, 0]
  a_rl: [0, 1, 0]
  k_rl: [1, 0, 0]
  a_rr: [0, 1, 0]
  k_rr: [1, 0, 0]

bodies:
  chassis: {type: spatial_body, points: [O], vectors: [ux, uy, uz], mass: 830, cog: [0.0166, 0, 0.532],
            inertia: [230, 900, 1000]}
  knuckle_fl: {type: spatial_body, points: [C_fl, L_fl], vectors: [a_fl, k_fl], mass: 16, cog: [1.035, 0.61, 0.25],
               inertia: [0.25, 0.25, 0.1]}
  knuckle_fr: {type: spatial_body, points: [C_fr, L_fr], vectors: [a_fr, k_fr], mass: 16, cog: [1.035, -0.61, 0.25],
               inertia: [0.25, 0.25, 0.1]}
  knuckle_rl: {type: spatial_body, points: [C_rl, L_rl], vectors: [a_rl, k_rl], mass: 16, cog: [-1.265, 0.60, 0.27],
               inertia: [0.25, 0.25, 0.1]}
  knuckle_rr: {type: spatial_body, points: [C_rr, L_rr], vectors: [a_rr, k_rr], mass: 16, cog: [-1.265, -0.60, 0.27],
               inertia: [0.25, 0.25, 0.1]}
  wheel_fl: {type: rotor, carrier: knuckle_fl, axis: a_fl, spin: theta_fl, mass: 14, cog: [1.035, 0.65, 0.275],
             inertia: [0.3, 0.5, 0.3]}
  wheel_fr: {type: rotor, carrier: knuckle_fr, axis: a_fr, spin: theta_fr, mass: 14, cog: [1.035, -0.65, 0.275],
             inertia: [0.3, 0.5, 0.3]}
  wheel_rl: {type: rotor, carrier: knuckle_rl, axis: a_rl, spin: theta_rl, mass: 14, cog: [-1.265, 0.65, 0.277],
             inertia: [0.3, 0.5, 0.3]}
  wheel_rr: {type: rotor, carrier: knuckle_rr, axis: a_rr, spin: theta_rr, mass: 14, cog: [-1.265, -0.65, 0.277],
             inertia: [0.3, 0.5, 0.3]}

joints:
  # Front double wishbones: lower arm pivots 0.34 m apart at y = 0.25, upper arm pivots
  # 0.26 m apart at y = 0.34 (shorter arm), upper ball joint 15 mm behind the axle (caster).
  lower_fl_front: {type: link, points: [L_fl, {body: chassis, at: [1.205, 0.25, 0.15]}]}
  lower_fl_rear: {type: link, points: [L_fl, {body: chassis, at: [0.865, 0.25, 0.15]}]}
  upper_fl_front: {type: link, points: [{body: knuckle_fl, at: [1.02, 0.57, 0.45]}, {body: chassis, at: [1.15, 0.34, 0.42]}]}
  upper_fl_rear: {type: link, points: [{body: knuckle_fl, at: [1.02, 0.57, 0.45]}, {body: chassis, at: [0.89, 0.34, 0.42]}]}
  # The tie rod's inner end is the rack end, sliding along the chassis's y axis by the
  # rack travel rack_fl, rack_fr (m, left +, from the centred position; driven below).
  tie_rod_fl: {type: link, points: [{body: knuckle_fl, at: [0.905, 0.58, 0.20]}, {body: chassis, at: [0.905, 0.26, 0.20]}],
              slide: {along: uy, coordinate: rack_fl}}
  lower_fr_front: {type: link, points: [L_fr, {body: chassis, at: [1.205, -0.25, 0.15]}]}
  lower_fr_rear: {type: link, points: [L_fr, {body: chassis, at: [0.865, -0.25, 0.15]}]}
  upper_fr_front: {type: link, points: [{body: knuckle_fr, at: [1.02, -0.57, 0.45]}, {body: chassis, at: [1.15, -0.34, 0.42]}]}
  upper_fr_rear: {type: link, points: [{body: knuckle_fr, at: [1.02, -0.57, 0.45]}, {body: chassis, at: [0.89, -0.34, 0.42]}]}
  tie_rod_fr: {type: link, points: [{body: knuckle_fr, at: [0.905, -0.58, 0.20]}, {body: chassis, at: [0.905, -0.26, 0.20]}],
              slide: {along: uy, coordinate: rack_fr}}
  # Rear MacPherson struts: the top mount (chassis, z = 0.75) on the strut axis of the
  # knuckle (through its point 0.35 m high, 4 cm outboard of the mount); lower A-arm as
  # in front; toe link 0.13 m behind the axle, parallel to the A-arm and as long (its arc
  # is the ball joint's: no bump steer).
  lower_rl_front: {type: link, points: [L_rl, {body: chassis, at: [-1.095, 0.25, 0.15]}]}
  lower_rl_rear: {type: link, points: [L_rl, {body: chassis, at: [-1.435, 0.25, 0.15]}]}
  strut_rl: {type: point_on_line, point: {body: chassis, at: [-1.265, 0.52, 0.75]}, on: {body: knuckle_rl, at: [-1.265, 0.56, 0.35]},
             direction: [{body: knuckle_rl, at: [-1.265, 0.56, 0.35]}, {body: knuckle_rl, at: [-1.265, 0.52, 0.75]}]}
  toe_rl: {type: link, points: [{body: knuckle_rl, at: [-1.395, 0.60, 0.14]}, {body: chassis, at: [-1.395, 0.25, 0.15]}]}
  lower_rr_front: {type: link, points: [L_rr, {body: chassis, at: [-1.095, -0.25, 0.15]}]}
  lower_rr_rear: {type: link, points: [L_rr, {body: chassis, at: [-1.435, -0.25, 0.15]}]}
  strut_rr: {type: point_on_line, point: {body: chassis, at: [-1.265, -0.52, 0.75]}, on: {body: knuckle_rr, at: [-1.265, -0.56, 0.35]},
             direction: [{body: knuckle_rr, at: [-1.265, -0.56, 0.35]}, {body: knuckle_rr, at: [-1.265, -0.52, 0.75]}]}
  toe_rr: {type: link, points: [{body: knuckle_rr, at: [-1.395, -0.60, 0.14]}, {body: chassis, at: [-1.395, -0.25, 0.15]}]}

coordinates:
  # Spring-damper lengths (m): lower seat on the knuckle to the top mount on the chassis.
  spring_len_fl: {type: distance, points: [{body: knuckle_fl, at: [1.035, 0.55, 0.18]}, {body: chassis, at: [1.035, 0.50, 0.60]}]}
  spring_len_fr: {type: distance, points: [{body: knuckle_fr, at: [1.035, -0.55, 0.18]}, {body: chassis, at: [1.035, -0.50, 0.60]}]}
  spring_len_rl: {type: distance, points: [{body: knuckle_rl, at: [-1.265, 0.56, 0.35]}, {body: chassis, at: [-1.265, 0.52, 0.75]}]}
  spring_len_rr: {type: distance, points: [{body: knuckle_rr, at: [-1.265, -0.56, 0.35]}, {body: chassis, at: [-1.265, -0.52, 0.75]}]}

inputs:
  steer: {unit: rad, range: [-0.6, 0.6]}       # mean road-wheel angle commanded (left +)
  throttle: {unit: "1", range: [0, 1]}
  brake: {unit: bar, range: [0, 150]}          # brake line pressure
  speed: {unit: m/s, range: [-5, 40]}          # cruise set point (forces.cruise)

drivers:
  # A left turn moves the steering arms (behind the axle) to the right: rack = -0.13 m x steer.
  rack_fl: {type: input, input: steer, scale: -0.13}
  rack_fr: {type: input, input: steer, scale: -0.13}

tires:
  tire: {type: tmeasy, file: tires/tmeasy_155_80R13.yaml}

forces:
  # Coil-overs, preloaded (compression) to hold the static corner loads at the design height.
  spring_fl: {type: coordinate_spring_damper, coordinate: spring_len_fl, stiffness: 20000, damping: 1300, preload: -2285}
  spring_fr: {type: coordinate_spring_damper, coordinate: spring_len_fr, stiffness: 20000, damping: 1300, preload: -2285}
  spring_rl: {type: coordinate_spring_damper, coordinate: spring_len_rl, stiffness: 18000, damping: 1100, preload: -1812}
  spring_rr: {type: coordinate_spring_damper, coordinate: spring_len_rr, stiffness: 18000, damping: 1100, preload: -1812}
  tire_fl: {type: wheel, centre: C_fl, axle: a_fl, rotor: wheel_fl, radius: 0.289, stiffness: 180000, damping: 300, tire: tire}
  tire_fr: {type: wheel, centre: C_fr, axle: a_fr, rotor: wheel_fr, radius: 0.289, stiffness: 180000, damping: 300, tire: tire}
  tire_rl: {type: wheel, centre: C_rl, axle: a_rl, rotor: wheel_rl, radius: 0.289, stiffness: 180000, damping: 300, tire: tire}
  tire_rr: {type: wheel, centre: C_rr, axle: a_rr, rotor: wheel_rr, radius: 0.289, stiffness: 180000, damping: 300, tire: tire}
  engine:
    type: engine_gearbox
    coordinates: [theta_rl, theta_rr]
    throttle: {type: input, input: throttle}
    full_load: {x: [900*pi/30, 2000*pi/30, 3000*pi/30, 4000*pi/30, 5000*pi/30, 6000*pi/30, 6500*pi/30],
                y: [62, 80, 89, 92, 88, 78, 0]}
    drag: {x: [900*pi/30, 3000*pi/30, 6500*pi/30], y: [8, 14, 30]}
    idle_speed: 900*pi/30
    gear_ratios: [3.45, 1.95, 1.30, 0.97, 0.78]
    final_drive: 4.06
    efficiency: 0.92
    upshift_speed: 5500*pi/30
    downshift_speed: 2000*pi/30
  cruise: {type: speed_control, coordinates: [theta_rl, theta_rr], rate: {type: input, input: speed, scale: 1/0.282},
           gain: 200, enabled: false}
  brake_fl: {type: brake, coordinate: theta_fl, pressure: {type: input, input: brake}, gain: 12, stiffness: 20000, damping: 50}
  brake_fr: {type: brake, coordinate: theta_fr, pressure: {type: input, input: brake}, gain: 12, stiffness: 20000, damping: 50}
  brake_rl: {type: brake, coordinate: theta_rl, pressure: {type: input, input: brake}, gain: 6, stiffness: 20000, damping: 50}
  brake_rr: {type: brake, coordinate: theta_rr, pressure: {type: input, input: brake}, gain: 6, stiffness: 20000, damping: 50}

outputs:
  cog: O
  velocity: {point: O, quantity: velocity}
  acceleration: {point: O, quantity: acceleration}
  heading_x: ux.x                   # yaw = atan2(heading_y, heading_x)
  heading_y: ux.y
  spin_fl: {coordinate: theta_fl, quantity: velocity}
  spin_fr: {coordinate: theta_fr, quantity: velocity}
  spin_rl: {coordinate: theta_rl, quantity: velocity}
  spin_rr: {coordinate: theta_rr, quantity: velocity}
  rack: rack_fl

solver:
  formulation: ali3p
  dt: 1e-3
  # Newton stops when its update is below 1e-8 times the car's extent (2.3 m): after the
  # 78 m of the J-turn inputs the car ends 2 um from where the 1e-11 full-Newton run ends
  # (1.06 iterations per step). At 1e-7 the steering ramp's first updates fall just below
  # the tolerance, each step keeps that bias, and the car ends 60 um off.
  tolerance: 1e-8
