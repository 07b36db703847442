# Defaults of the fuzzy hydraulic differential servo cylinder (model `hdc`), ROS 2 params file.
#   ros2 run fuzzy_hdc_ros hdc_node --ros-args --params-file config/hdc.yaml
# Every physical name below is a field of fuzzy_hdc_ros.models.hdc.HdcParams (SI units).
# Sources (details in docs/HDC.md): a 32 mm bore / 22 mm rod x 200 mm servo cylinder with
# 50 cm^3 of hose per side on a 20 L/min servo valve; friction from Jelali and Kroll,
# Hydraulic Servo-systems (2003), 7.2; model choices and studies: docs/HDC.md.
# Floats are written with a decimal point so that YAML and ROS read them as doubles.
# Every physical parameter may instead be a fuzzy number, [a, b, c] or [a, b, c, d] (SI units;
# config/hdc_uncertain.yaml declares the uncertain ones with their sources).
/**:
  ros__parameters:
    model: hdc
    alpha_levels: 11            # K levels 0, 0.1, ..., 1
    choice: floor               # paper's rule 4 (docs/HDC.md: rule 5 grows without bound at rest)
    solution: gh                # the fuzzy Euler method with the choice rule; extension: the
                                # sampled attainable set (docs/UNCERTAINTY.md)
    method: semi-implicit       # symplectic Euler: stable in every state at this dt for any
                                # friction; explicit = the paper's Euler, stable here only
                                # while viscous friction outweighs its anti-damping near the
                                # bottom stop (docs/HDC.md, studies hdc_stability, hdc_steps)
    dt: 1.0e-5                  # s; below the measured stability limit of both methods and
                                # their 1 % accuracy limit (docs/HDC.md)
    eps: 1.0e-3                 # m/s, fuzzy Sgn(v) transition half-width (model choice)
    delta: 0.6                  # 1, fuzzy signum core shrink (the paper's Section 4 value)
    valve_eps: 0.01             # 1, fuzzy Sgn(U) transition half-width (1 % of the range)

    # cylinder (docs/HDC.md parameter table)
    piston_area_a: 8.04e-4      # m^2, A_A, 32 mm bore
    area_ratio: 1.9             # 1, phi = A_A / A_B, 22 mm rod (A_B = 4.23e-4 m^2)
    stroke: 0.2                 # m, H; end stops at 0 and H
    mass: 20.0                  # kg, piston, rod and load
    bulk_modulus: 1.0e+9        # Pa, effective E: mineral oil 1.4e+9 to 1.6e+9, softened by the
                                # hoses to 0.8e+9 .. 1.2e+9 (Merritt 1967 ch. 2: 0.69e+9 for
                                # design when unknown); the middle of that range
    pipe_volume: 5.0e-5         # m^3, V_pipe per side (valve to chamber: 50 cm^3 of hose)
    supply_pressure: 1.0e+7      # Pa absolute, p0 = 10 MPa
    tank_pressure: 1.0e+5        # Pa absolute, pt = 0.1 MPa
    valve_flow_gain: 1.8e-7     # m^3/(s Pa^0.5), B_v K_v at U = 1 (20 L/min at 35 bar per land)
    # friction F_f = mu v + Sgn(v) (F_c + F_s exp(-|v|/alpha)), Jelali and Kroll 7.2
    viscous_friction: 175.0     # N s/m, mu
    coulomb_friction: 120.0     # N, F_c
    stiction_friction: 65.0     # N, F_s
    stribeck_velocity: 0.0174   # m/s, alpha
    # additions to the paper (docs/HDC.md)
    sqrt_regularization: 1.0e+3  # Pa, R(x) linear below this drop; 0 = exact sqrt (study: HDC.md)
    cavitation_pressure: 1.0e+4  # Pa absolute, floor of both chamber pressures
    # servo valve (docs/HDC.md): the spool x_v follows U; order 0 = the ideal valve x_v = U
    valve_order: 0.0            # 0 none (the paper's model), 1 first-order lag, 2 second order
    valve_bandwidth: 100.0      # Hz, corner (order 1) or natural = -90 deg (order 2) frequency;
                                # typical of 20 L/min two-stage servo valves (Moog G761 class
                                # catalogues); proportional valves: tens of Hz
    valve_damping: 0.7          # 1, order 2; typical of second-order servo-valve fits (Thayer,
                                # Moog Technical Bulletin 103, 1965)
    # leakage, laminar (docs/HDC.md): 0 = none (the paper's model)
    valve_leakage: 0.0          # m^3/(s Pa), C_v per metering land; typical 1e-13 .. 1e-12:
                                # C_v = null leakage / (ps - pt), e.g. 0.5 L/min at 210 bar
                                # gives 4e-13 (servo-valve catalogues' internal leakage)
    disturbance_spread: 0.0     # N, unknown load: offsets added to the commanded F_d (a fuzzy
                                # number in config/hdc_uncertain.yaml); 0 = none
    piston_leakage: 0.0         # m^3/(s Pa), C_i across the piston; a clearance-gap piston
                                # (32 mm, 10 um, 20 mm, ISO VG 32 at 40 C) gives 1.5e-14 by
                                # pi d c^3 / (12 eta L) (Merritt ch. 3); sealed pistons ~0

    # thresholds of the choice rules (support widths, state units)
    uncertainty_floor_position: 1.0e-4      # m
    uncertainty_floor_velocity: 1.0e-3      # m/s
    uncertainty_floor_pressure_a: 1.0e+4     # Pa
    uncertainty_floor_pressure_b: 1.0e+4     # Pa
    small_velocity: 5.0e-3             # m/s, rule 5: velocity uncertainty grows below this |v|

    # initial state (crisp): mid-stroke, at rest, pressures at the static balance
    # pA A_A = pB A_B on the extension orifice line: pA = (p0 + phi^2 pt) / (phi^3 + 1)
    initial_position: 0.1       # m
    initial_velocity: 0.0       # m/s
    initial_pressure_a: 1318361.1  # Pa
    initial_pressure_b: 2504886.1  # Pa (= phi pA)
