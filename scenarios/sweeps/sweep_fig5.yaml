# Sweeps of the paper's Fig. 5 experiment (docs/sweeps.md):
#   hybrid-sim sweep scenarios/sweeps/sweep_fig5.yaml --sweep fig5_stiffness_damping
fig5_stiffness_damping:
  description: "Fig. 5 robustness map: plate stiffness K_e x force damping D_z (no gain design)"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  overrides:
    gain_design: null        # D_z as given, not designed
  factors:
  - path: environment.stiffness_N_per_m
    log_range: {start: 300, stop: 3000, num: 6}
  - path: controller.damping_N_s_per_m[2]
    values: [40.0, 80.0, 163.4, 300.0]

fig5_stiffness_mismatch:
  description: "Fig. 5 with D_z designed for an estimate K_est of the plate stiffness; the plate has K_e = K_est * ratio"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {log_range: {start: 0.25, stop: 4.0, num: 9}}

fig5_velocity_loop_random:
  description: "Fig. 5 under uncertain T_VR and sensor noise: Latin hypercube of 16 points"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  factors:
  - random:
      method: latin_hypercube
      seed: 1
      samples: 16
      axes:
      - {path: velocity_loop.time_constants_s, log_uniform: {low: 0.015, high: 0.06}}
      - {path: sensor.noise_std_N, uniform: {low: 0.0, high: 0.2}}
      - {path: environment.contact_damping_N_s_per_m, normal: {mean: 100.0, std: 10.0}}

fig5_tvr_mismatch:
  description: "Fig. 5 with D_z designed for T_VR,est = 0.03 s; the arm's loop has T_VR = T_VR,est * ratio"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  factors:
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {values: [0.5, 0.75, 1.0, 1.5, 2.0]}
