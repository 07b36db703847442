# docs/HDC.md, "Step-size study": the cylinder's core error and support widths against dt,
# both integrators, both fallbacks (offline/studies/hdc_steps.py as a sweep). Default
# parameters, K = 11, rule floor, 0.2 s from a crisp state at rest on the balance pressures;
# reference: semi-implicit Euler at dt = 1e-6 s with the same fallback.
#   free:       U = square 0.3 at 5 Hz from y = 0.1 m (no stop, no floor)
#   stop:       U = 1 from 0.17 m (impact on the stop at H), U = -1 from t = 0.1 s
#   cavitation: U = 1 with an assisting load F_d = -3000 N from 0.02 m, U = -0.3 from 0.1 s
# Regenerate the table:
#   fuzzy-hdc sweep config/sweeps/hdc_steps.yaml -o out/sweeps/hdc_steps --markdown docs/HDC.md
description: cylinder step-size study
base:
  model: hdc
  K: 11
  choice: floor
  t_end: 0.2
  sample_period: 1.0e-4
cases:
  - {label: free, fallback: g-difference, input: "square:0.3,5", initial.position: 0.1}
  - {label: stop, fallback: g-difference, input: "step:0.1,-1,1", initial.position: 0.17}
  - {label: cavitation, fallback: g-difference, input: "step:0.1,-0.3,1",
     disturbance: "const:-3000", initial.position: 0.02}
  - {label: free, fallback: hukuhara, input: "square:0.3,5", initial.position: 0.1}
  - {label: stop, fallback: hukuhara, input: "step:0.1,-1,1", initial.position: 0.17}
  - {label: cavitation, fallback: hukuhara, input: "step:0.1,-0.3,1",
     disturbance: "const:-3000", initial.position: 0.02}
axes:
  method: [explicit, semi-implicit]
  dt: [2.0e-6, 5.0e-6, 1.0e-5, 2.0e-5, 5.0e-5, 1.0e-4, 2.0e-4, 5.0e-4, 1.0e-3]
reference:
  method: semi-implicit
  dt: 1.0e-6
table:
  columns: [label, fallback, method, dt, status, core_error_rel.position,
            core_error_rel.velocity, core_error_rel.pressure_a, core_error_rel.pressure_b,
            max_width.velocity, max_width.pressure_a, max_width.pressure_b,
            max_width_ratio.position, max_width_ratio.velocity, max_width_ratio.pressure_a,
            max_width_ratio.pressure_b, fallbacks]
