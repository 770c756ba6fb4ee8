# TMeasy parameters of the 1/10-scale car's tire (twin/models/f1tenth.yaml). NOT MEASURED.
# From the car facts in DESIGN.md: circumference 0.319 m (r0 = 0.0508 m) and a cornering
# stiffness of about 150 N/rad per axle, i.e. 75 N/rad per tire at the nominal load; the
# rest is an engineer's guess for a small rubber tire on a smooth floor. Pairs are
# [value at fz_nominal, value at 2 fz_nominal]; docs/tires.md has the schema.
tmeasy:
  description: "1/10-scale car tire, engineer's guess around the stated cornering stiffness"
  # The car weighs 32.7 N: 5.7 N on each front and 10.6 N on each rear tire; 8 N between.
  fz_nominal: 8
  unloaded_radius: 0.0508
  # A soft small tire: 0.8 mm static deflection at 8 N.
  vertical_stiffness: 10000
  longitudinal:
    df0: [120, 220]        # 15 Fz per unit slip; >= 2 f_max / s_max
    s_max: [0.15, 0.14]
    f_max: [7.2, 13.6]     # friction 0.9 and 0.85
    s_slide: [0.5, 0.7]
    f_slide: [6.4, 12.0]
  lateral:
    df0: [75, 130]         # the stated 150 N/rad per axle at the nominal load
    s_max: [0.22, 0.24]
    f_max: [7.0, 13.0]
    s_slide: [0.6, 0.8]
    f_slide: [6.2, 11.6]
  trail:
    n0: [0.178, 0.190]
    sy0: [0.20, 0.20]
    sye: [0.45, 0.50]
  rolling_resistance: [0.015, 0.016]
  deflection:
    cx: 2000
    dx: 5
    cy: 1500
    dy: 4
  v_normalizing: 0.01
  v_standstill: 0.05
