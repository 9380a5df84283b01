tune_tuned_verify:
  description: "hybrid-sim tune: the tuned gains over the uncertainty box"
  base: {file: /work/wt-tune3/docs/figures/tune/classical_margin/tune_tuned.yaml, scenario: tune_tuned}
  factors:
  - path: reference.speed_m_per_s
    values: [0.03]
  - path: velocity_loop.time_constants_s
    values: [[0.015, 0.015, 0.015, 0.015, 0.015, 0.015, 0.015], [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03], [0.06, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06]]
  - path: environment.stiffness_N_per_m
    values: [250.0, 499.99999999999994, 1000.0, 2000.0000000000002, 4000.0]
