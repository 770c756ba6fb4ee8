# Three-wheel electric kick-scooter with a rigid 80 kg rider, for vertical dynamics
# (DESIGN.md, the seed scooter study). Planar: x forward, y up, the road's x-z plane.
#
# From the seed study: rigid rider 80 kg; one front and two rear solid tyres, vertical
# spring-damper rear 87 N/mm and 800 N s/m, front 139 N/mm and 750 N s/m; optional front
# suspension (prismatic, spring, light damper b = 50 N s/m, 17 mm stroke with hard stops,
# Coulomb/Stribeck/viscous friction); wheelbase 0.80 m; the track of seven 2 mm x 8 cm
# steps spaced 65 cm; accelerometers on handlebar, fork and footrest.
#
# ASSUMED here (the seed's values are not at hand; each plausible for such a scooter):
#   - the rear tyre values are per tyre: the two rear tyres act together (planar model)
#     as one wheel of 2 x 87 N/mm and 2 x 800 N s/m;
#   - wheel radius 0.10 m (8-inch solid tyres), front and rear;
#   - frame (deck, battery, steering column, handlebar) 14 kg, cog 0.40 m ahead of the
#     rear axle and 0.20 m up, pitch inertia 1.2 kg m^2 about its cog;
#   - rider: cog 0.40 m ahead of the rear axle and 1.05 m up, pitch inertia 12 kg m^2
#     about the rider's cog (a standing adult); rigid, welded to the frame (the rider and
#     frame are one body below, with the combined mass properties written out);
#   - steering axis raked 15 deg (top behind bottom), through the front wheel centre;
#     handlebar on it 0.95 m from the wheel centre (1.02 m above the ground);
#   - fork 1.0 kg, front wheel 1.5 kg, the two rear wheels together 3.0 kg (discs);
#   - front suspension spring 200 N/mm (the stiffest of the study's 200/160/120), no
#     preload: its free length is the top-out length, and the stops allow 17 mm of
#     compression from there; friction 4 N Coulomb, 2 N Stribeck peak above it;
#   - tyre longitudinal force: twin/models/tires/scooter_solid_8in.tir (an assumed
#     Magic Formula set, see the file); the rear wheels are driven at a constant spin
#     (a speed-controlled hub motor), the front wheel rolls freely.
#
# Variants (all in this file):
#   - front suspension: `drivers: s: enabled: true` (default) locks the fork
#     (the rigid scooter); false lets it work on its spring, damper, stops and friction;
#   - speed: `drivers: theta_r` spins the rear wheels at -v / r (v in m/s, r = 0.1 m);
#     the speed that results is v times the ratio of the effective rolling radius to r
#     (minus the slip that carries the rolling resistance), about 0.99 v;
#   - the road: the seven-step track from x = 4 m, after 4 m of flat road to settle.
format: twin-model/1
name: scooter
description: three-wheel kick-scooter, rigid rider, optional front suspension (planar)
dimension: 2
gravity: [0, -9.81]

points:
  R: [0, 0.1]                      # rear wheel centre (rear axle)
  Rr: [0.05, 0.1]                  # a point of the rear wheels (their spin)
  Sb: [0.80 - 0.20*sin(15*deg), 0.1 + 0.20*cos(15*deg)]   # steering head, bottom (frame)
  St: [0.80 - 0.45*sin(15*deg), 0.1 + 0.45*cos(15*deg)]   # steering head, top (frame)
  F: [0.80, 0.1]                   # front wheel centre (fork; accelerometer)
  G: [0.80 - 0.25*sin(15*deg), 0.1 + 0.25*cos(15*deg)]    # fork top, slides on the head axis
  Fr: [0.85, 0.1]                  # a point of the front wheel (its spin)

bodies:
  # Frame 14 kg at (0.40, 0.20), 1.2 kg m^2, and rider 80 kg at (0.40, 1.05), 12 kg m^2:
  # combined mass, cog and inertia about the combined cog (parallel axes).
  frame_and_rider:
    type: planar_body
    points: [R, St, Sb]
    mass: 14 + 80
    cog: [0.40, (14*0.20 + 80*1.05)/94]
    inertia: 1.2 + 14*(0.20 - (14*0.20 + 80*1.05)/94)^2 + 12 + 80*(1.05 - (14*0.20 + 80*1.05)/94)^2
  rear_wheels: {type: planar_body, points: [R, Rr], mass: 3.0, cog: [0, 0.1], inertia: 0.5*3.0*0.1^2}
  fork: {type: planar_body, points: [F, G], mass: 1.0, cog: [0.80 - 0.125*sin(15*deg), 0.1 + 0.125*cos(15*deg)],
         inertia: 1.0*0.25^2/12}
  front_wheel: {type: planar_body, points: [F, Fr], mass: 1.5, cog: [0.80, 0.1], inertia: 0.5*1.5*0.1^2}

joints:
  # The fork slides along the steering head axis without turning.
  steering_head: {type: prismatic, points: [Sb, G], axis: [Sb, St], orientation: [[Sb, St], [F, G]]}

coordinates:
  s: {type: distance, points: [Sb, G], axis: [Sb, St]}     # fork travel: 0.05 m at top-out, grows in compression
  theta_r: {type: angle, from: x, to: [R, Rr], initial: 0}  # rear wheel spin angle

drivers:                           # keyed by the coordinate they drive
  s: {enabled: true, type: constant, value: 0.05}                 # the fork lock; false: the front suspension works
  theta_r: {type: polynomial, coefficients: [0, -(6/3.6)/0.1]}    # the rear drive, 6 km/h

road:
  type: scooter_track
  count: 7
  height: 0.002
  plateau_length: 0.08
  pitch: 0.65
  edge_length: 0.001
  first_step_x: 4.0
  x_start: -1.0
  x_end: 12.0

tires:
  solid: {type: magic_formula, file: tires/scooter_solid_8in.tir}

forces:
  rear_tyres: {type: wheel, centre: R, rim: Rr, radius: 0.1, stiffness: 2*87e3, damping: 2*800, tire: solid}
  front_tyre: {type: wheel, centre: F, rim: Fr, radius: 0.1, stiffness: 139e3, damping: 750, tire: solid}
  fork_spring: {type: coordinate_spring_damper, coordinate: s, stiffness: 200e3, damping: 50, free_length: 0.05}
  fork_stops: {type: hard_stop, coordinate: s, lower: 0.05, upper: 0.067, stiffness: 2e7, damping: 2000}
  fork_friction: {type: friction, coordinate: s, coulomb: 4, static_peak: 2, stribeck_velocity: 0.01,
                  smoothing_velocity: 1e-3}

outputs:
  travel: R.x                                            # rear axle position, m
  rear_axle: R
  front_axle: F
  fork_travel: s
  # Accelerometer sites (m/s^2, world axes, y vertical; gravity not included). The
  # handlebar and the footrest are frame locations (no coordinates of their own):
  # handlebar on the steering axis 0.95 m from the wheel centre, footrest on the deck.
  handlebar_acc: {body: frame_and_rider, at: [0.80 - 0.95*sin(15*deg), 0.1 + 0.95*cos(15*deg)], quantity: acceleration}
  fork_acc: {point: F, quantity: acceleration}
  footrest_acc: {body: frame_and_rider, at: [0.40, 0.14], quantity: acceleration}
  speed: {point: R, quantity: velocity}

initial:
  velocities:                      # rolling at 6 km/h: frame in translation, wheels spinning
    R: [6/3.6, 0]
    St: [6/3.6, 0]
    Fr: [6/3.6, -0.05*(6/3.6)/0.1]

solver:
  formulation: ali3p
  dt: 1/25600
