# docs/REPRODUCTION.md, "Step-size study": the figures' five rules at dt = 1e-2 ... 1e-5 s
# (T = 20 s), where the default dt = 1e-5 s comes from.
# Regenerate the table:
#   fuzzy-hdc sweep config/sweeps/paper_steps.yaml -o out/sweeps/paper_steps \
#       --markdown docs/REPRODUCTION.md
description: paper Section 4, step-size study
base:
  model: dry_friction
  K: 11
  method: explicit
  t_end: 20.0
  sample_period: 0.01
  input: sin
axes:
  choice: [hukuhara, core_growth, certain, floor, friction]
  dt: {start: 1.0e-2, stop: 1.0e-5, factor: 0.1}
table:
  columns: [choice, dt, final_core.position, final_width.position, final_width.velocity,
            max_width.velocity, divergence_time]
