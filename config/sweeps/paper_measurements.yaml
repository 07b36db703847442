# docs/REPRODUCTION.md, "Measurements": the seed paper's Section 4 experiments (dry friction,
# equation (2)), one row each: offline/paper.py's EXPERIMENTS as cases.
#   y'' + a y' + mu Sgn(y') + y = sin t, a = 1, mu = 0.4, eps = 1e-4, delta = 0.6,
#   y(0) = 0, v(0) = 1 (crisp), K = 11, dt = 1e-5 s, T = 20 s
# Regenerate the table:
#   fuzzy-hdc sweep config/sweeps/paper_measurements.yaml -o out/sweeps/paper_measurements \
#       --markdown docs/REPRODUCTION.md
description: paper Section 4, the experiments of the figures and the conclusions
base:
  model: dry_friction
  K: 11
  method: explicit
  dt: 1.0e-5
  t_end: 20.0
  sample_period: 0.01
  input: sin
cases:
  - {label: fig1_hukuhara, choice: hukuhara}
  - {label: fig2_core_growth, choice: core_growth}
  - {label: rule3_certain, choice: certain}
  - {label: fig3_floor, choice: floor}
  - {label: fig4_friction, choice: friction}
  - {label: eps0_crisp_init, choice: hukuhara, params.eps: 0.0}
  - {label: eps0_fuzzy_init, choice: friction, params.eps: 0.0,
     initial.position: [-0.01, 0.0, 0.0, 0.01]}
  - {label: delta1_friction, choice: friction, params.delta: 1.0}
table:
  metrics: [paper]
  columns: [label, final_width.position, final_width.velocity, max_width.position,
            max_width.velocity, paper.rate_y, paper.mean_w_v_slow, paper.mean_w_v_fast,
            paper.min_w_y_late, final_core.position, divergence_time]
