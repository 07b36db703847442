# hdc_node with the seed paper's dry-friction experiment (Section 4, equation (2)):
#   y'' + a y' + mu Sgn(y') + y = u(t), a = 1, mu = 0.4, eps = 1e-4, delta = 0.6,
#   y(0) = 0, v(0) = 1 (crisp). u comes from the valve_voltage topic, e.g.
#   fuzzy-hdc command sine:1,0.159155 (u = sin t).
# Run: hdc_node --ros-args --params-file config/dry_friction.yaml
/**:
  ros__parameters:
    model: dry_friction
    a: 1.0
    mu: 0.4
    eps: 1.0e-4
    delta: 0.6
    alpha_levels: 11
    choice: friction
    uncertainty_floor_position: 0.05
    uncertainty_floor_velocity: 0.05
    small_velocity: 0.05
    initial_position: 0.0
    initial_velocity: 1.0
    rate_hz: 100.0
    dt: 1.0e-5
    command_timeout: 0.0   # u is a test signal, not a valve: hold the last value
    max_valve_voltage: 10.0
