# docs/REPRODUCTION.md, "The conclusions' experiments, every rule": the paper's conclusions
# (eps = 0, delta = 1) tried with every choice rule, with crisp and fuzzy initial values.
# Regenerate the table:
#   fuzzy-hdc sweep config/sweeps/paper_conclusions.yaml -o out/sweeps/paper_conclusions \
#       --markdown docs/REPRODUCTION.md
description: paper Section 4 conclusions, every rule
base:
  model: dry_friction
  K: 11
  method: explicit
  dt: 1.0e-5
  t_end: 20.0
  sample_period: 0.01
  input: sin
cases:
  - {label: "eps=0, crisp init", params.eps: 0.0}
  - {label: "eps=0, fuzzy y(0)", params.eps: 0.0, initial.position: [-0.01, 0.0, 0.0, 0.01]}
  - {label: "eps=1e-4, fuzzy y(0)", initial.position: [-0.01, 0.0, 0.0, 0.01]}
  - {label: "delta=1", params.delta: 1.0}
axes:
  choice: [hukuhara, core_growth, certain, floor, friction]
table:
  metrics: [paper]
  columns: [label, choice, max_width.position, max_width.velocity, final_width.velocity,
            paper.rate_y, divergence_time]
