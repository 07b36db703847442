# The cylinder of config/hdc.yaml with its uncertain terms declared as fuzzy numbers
# [a, b, c, d] (support [a, d], core [b, c]; SI units). Parameters not listed here keep the
# defaults of config/hdc.yaml (the model's dataclass defaults).
#   ros2 run fuzzy_hdc_ros hdc_node --ros-args --params-file config/hdc_uncertain.yaml
#   fuzzy-hdc simulate --params-file config/hdc_uncertain.yaml --input sine:0.5,1 --plot u.png
# The seed paper names friction (which changes as the oil warms up) and the external
# disturbance force as the terms under non-statistical uncertainty; the bulk modulus is the
# least known property of a rig with hoses.
/**:
  ros__parameters:
    model: hdc
    # The bands are the attainable set: the envelope of the crisp trajectories these ranges
    # allow, per alpha-cut (docs/UNCERTAINTY.md), with its error estimate in /diagnostics.
    # solution: gh gives the paper's fuzzy Euler method instead.
    solution: extension
    extension_edge_points: 0    # the cut boxes' vertices; the live refinement adds points
    extension_refine_samples: 1024  # along their edges and faces around the extreme samples
    extension_dt: 1.0e-4        # s, the samples' step (1 % of every state's range)
    # Viscous friction: film shear, proportional to the oil's viscosity. For an ISO VG 32
    # mineral oil (ISO 3448: 32 cSt at 40 C; viscosity index 100, so about 5.4 cSt at 100 C)
    # the Walther equation of ASTM D341 gives 50.6 / 39.9 / 32.0 / 26.0 / 21.5 cSt at
    # 30 / 35 / 40 / 45 / 50 C. With 175 N s/m (Jelali and Kroll 7.2) at 40 C: the core is
    # the oil between 35 and 45 C, the support between 30 and 50 C (175 x 0.672, 0.814,
    # 1.247, 1.582).
    viscous_friction: [117.6, 142.4, 218.2, 276.8]
    # Coulomb and static friction of the seals: they change with pressure, temperature and
    # wear (measured friction against pressure and speed: Sarbu et al., Polymers 16 (2024)
    # 157). No data sheet gives a range for this seal: an assumed +-10 % core and +-25 %
    # support around Jelali and Kroll's 120 N and 65 N.
    coulomb_friction: [90.0, 108.0, 132.0, 150.0]
    stiction_friction: [48.75, 58.5, 71.5, 81.25]
    # Effective bulk modulus of oil with hoses: 0.8e9 to 1.2e9 Pa (Merritt, Hydraulic Control
    # Systems, 1967, ch. 2: hoses and entrained air lower the oil's 1.4e9 to 1.6e9 Pa);
    # the core is the middle of that range.
    bulk_modulus: [0.8e+9, 0.95e+9, 1.05e+9, 1.2e+9]
    # Unknown external load added to the commanded disturbance_force: a design assumption of
    # up to +-5 % of the cylinder's largest force A_A (p0 - pt) = 7.96 kN (+-400 N), most
    # likely within +-150 N.
    disturbance_spread: [-400.0, -150.0, 150.0, 400.0]
