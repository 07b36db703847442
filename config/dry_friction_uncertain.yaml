# The seed paper's dry-friction experiment (Section 4, equation (2)) with its uncertain terms
# declared as fuzzy numbers [a, b, c, d] (support [a, d], core [b, c]):
#   y'' + a y' + mu Sgn(y') + y = u(t) + d, y(0) = 0, v(0) = 1.
# The paper names friction and the external disturbance as the terms under non-statistical
# uncertainty but gives no ranges for this dimensionless equation: the ranges below are an
# illustration, +-10 % core and +-20 % support around a = 1 and mu = 0.4, and an unknown
# input offset d of at most 5 % of u's amplitude.
#   hdc_node --ros-args --params-file config/dry_friction_uncertain.yaml
#   fuzzy-hdc simulate --params-file config/dry_friction_uncertain.yaml --overlay-extension --plot d.png
/**:
  ros__parameters:
    model: dry_friction
    a: [0.8, 0.9, 1.1, 1.2]
    mu: [0.32, 0.36, 0.44, 0.48]
    disturbance_spread: [-0.05, 0.0, 0.0, 0.05]
    eps: 1.0e-4
    delta: 0.6
    alpha_levels: 11
    initial_position: 0.0
    initial_velocity: 1.0
    rate_hz: 100.0
    dt: 1.0e-5
    command_timeout: 0.0   # u is a test signal, not a valve: hold the last value
    max_valve_voltage: 10.0
