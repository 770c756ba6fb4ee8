# TMeasy parameters of a 155/80 R13 small-car tire (load index 79: 437 kg = 4287 N maximum
# load, 2.2 bar). NOT MEASURED: every number is an engineering assumption, reasoned below,
# in the spirit of G. Rill, "An Engineer's Guess on Tyre Parameter made possible with
# TMeasy" (2017). Replace them with fitted values before any quantitative use.
# Schema and equations: docs/tires.md. Pairs are [value at fz_nominal, value at 2 fz_nominal].
# Units: SI (N, m, s); slips are dimensionless (sx = -vsx / (rD |omega| + vN)).
tmeasy:
  description: "155/80 R13 small-car tire, engineer's guess (not measured)"
  # A small car of about 1100 kg puts 2700-3000 N on a front wheel; 3000 N is 70 % of the
  # load-index maximum, the usual choice of a nominal load.
  fz_nominal: 3000
  # Geometry: rim 13 in = 330.2 mm, sidewall 0.80 x 155 mm = 124 mm:
  # r0 = 165.1 + 124 = 289.1 mm.
  unloaded_radius: 0.289
  # Radial stiffness of a small car tire at 2.2 bar: 150-200 kN/m; 180 kN/m gives a static
  # deflection of 16.7 mm at the nominal load (contact length 2 sqrt(r0 dz) = 139 mm).
  vertical_stiffness: 180000
  longitudinal:
    # Longitudinal slip stiffness about 20 Fz per unit slip at FzN, degressive with load.
    # Must be >= 2 f_max / s_max (53.3 kN and 107.3 kN here).
    df0: [62000, 115000]
    # Peak at 12 % slip (11 % at double load): typical dry asphalt.
    s_max: [0.12, 0.11]
    # Peak friction 1.07 at FzN, 0.98 at 2 FzN (friction decreases with load).
    f_max: [3200, 5900]
    # Full sliding from 50 % (80 %) slip, sliding friction about 0.95 and 0.90.
    s_slide: [0.50, 0.80]
    f_slide: [2900, 5400]
  lateral:
    # Cornering stiffness: about 0.84 kN/deg at 3 kN (16 Fz per rad), 80 kN/rad at 6 kN.
    df0: [48000, 80000]
    # Peak at a lateral slip of 0.18 (about 10 deg), a little later at double load.
    s_max: [0.18, 0.20]
    # Lateral peak friction 1.0 and 0.93: a little lower than longitudinal.
    f_max: [3000, 5600]
    s_slide: [0.60, 0.80]
    f_slide: [2850, 5300]
  trail:
    # Pneumatic trail n/L at zero slip about 1/6 of the contact length (Rill's
    # passenger-car values 0.178 / 0.190), crossing zero at sy0, back to zero at syE.
    n0: [0.178, 0.190]
    sy0: [0.20, 0.20]
    sye: [0.45, 0.50]
  # Rolling resistance coefficient fr (My = -fr rs Fz): 0.010-0.012 for a car tire on
  # asphalt, a little higher at higher load.
  rolling_resistance: [0.010, 0.011]
  deflection:
    # Tread/carcass stiffness and damping in the road plane (Rill: 100-200 kN/m and a few
    # hundred N s/m for passenger cars; smaller tire: lower lateral stiffness).
    cx: 150000
    dx: 300
    cy: 110000
    dy: 250
  # vN in the slip denominators: small against driving speeds.
  v_normalizing: 0.01
  # Below 0.1 m/s the contact patch may stick (stand-still, parking).
  v_standstill: 0.1
