# The quick variant of uncertainty_gap.yaml: the cylinder for 0.5 s instead of 2 s (as the
# study's --quick); no docs table comes from it.
# The gap between each choice rule's gH bands and the attainable set (solution: extension,
# N = 64 Sobol samples per level): offline/studies/uncertainty.py's gap table as a sweep.
#   dry_friction:           equation (2) with y0 = (-0.05, 0, 0.05), v0 = (0.9, 1, 1.1)
#   dry_friction_uncertain: config/dry_friction_uncertain.yaml (fuzzy a, mu, input offset)
#   hdc_uncertain:          config/hdc_uncertain.yaml driven by U = sine:0.5,1 for 0.5 s
# Run:
#   fuzzy-hdc sweep config/sweeps/uncertainty_gap_quick.yaml -o out/sweeps/uncertainty_gap_quick \
#       --markdown out/sweeps/uncertainty_gap_quick.md
description: gH against the attainable set, every rule (the cylinder for 0.5 s)
base:
  K: 11
cases:
  - {label: dry_friction, model: dry_friction, dt: 1.0e-3, t_end: 20.0, sample_period: 0.1,
     input: sin, initial.position: [-0.05, 0.0, 0.0, 0.05],
     initial.velocity: [0.9, 1.0, 1.0, 1.1]}
  - {label: dry_friction_uncertain, params_file: ../dry_friction_uncertain.yaml, dt: 1.0e-3,
     t_end: 20.0, sample_period: 0.1, input: sin}
  - {label: hdc_uncertain, params_file: ../hdc_uncertain.yaml, dt: 1.0e-5, t_end: 0.5,
     sample_period: 0.01, input: "sine:0.5,1"}
axes:
  choice: [hukuhara, core_growth, certain, floor, friction, linear_width]
extension:
  samples: 64
table:
  columns: [label, choice, status, contain0.position, ratio0.position, contain0.velocity,
            ratio0.velocity, contain0.pressure_a, ratio0.pressure_a, contain0.pressure_b,
            ratio0.pressure_b, contain1.position, ratio1.position, contain1.velocity,
            ratio1.velocity, contain1.pressure_a, ratio1.pressure_a, contain1.pressure_b,
            ratio1.pressure_b]
