# The seed paper's dry-friction experiment (Section 4, equation (2)) for every choice rule,
# across the fuzzy signum's eps and delta: 5 x 3 x 3 = 45 scenarios of 2 million steps.
#   y'' + a y' + mu Sgn(y') + y = sin t,  y(0) = 0, v(0) = 1 (crisp),  K = 11, dt = 1e-5 s
# Run (docs/SWEEPS.md):
#   fuzzy-hdc sweep config/sweeps/dry_friction_rules.yaml -o out/sweeps/dry_friction_rules \
#       --markdown docs/SWEEPS.md
description: paper Section 4, rules x eps x delta
base:
  model: dry_friction
  K: 11
  dt: 1.0e-5
  t_end: 20.0
  sample_period: 0.01
  input: sin
  params: {a: 1.0, mu: 0.4}
  initial: {position: 0.0, velocity: 1.0}
axes:
  choice: [hukuhara, core_growth, certain, floor, friction]
  params.eps: {start: 1.0e-4, stop: 1.0e-2, factor: 10}
  params.delta: [0.2, 0.6, 1.0]
table:
  columns: [choice, params.eps, params.delta, status, max_width.position, max_width.velocity,
            final_width.position, final_width.velocity, divergence_time]
