# The paper's robustness claim put to the test (docs/robustness.md).
#
# Gains are designed for the ESTIMATES K_e = 1000 N/m and T_VR = 0.03 s; the
# plant has the TRUE values K_e = 1000 * ratio (0.25x to 4x, log grid) and
# T_VR = 0.03 * ratio (0.5x to 2x, log grid). K_P = T_VR,est^-1 / 4 in every
# sweep (the controller knows only the estimate). The gain design takes the
# estimate of the spring alone (1000 N/m; the 1e5 N/m contact in series
# lowers it by 1 %).
#
#   hybrid-sim sweep scenarios/sweeps/robustness.yaml --sweep robustness_discrete --workers 2
#   hybrid-sim robustness scenarios/sweeps/robustness.yaml --sweep robustness_discrete \
#       --results results/robustness_discrete

robustness_discrete:
  description: "D designed at Ts for damping ratio 1 (the sampled design), true K_e and T_VR varied"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {log_range: {start: 0.25, stop: 4.0, num: 9}}
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {log_range: {start: 0.5, stop: 2.0, num: 7}}

robustness_continuous:
  description: "D designed in continuous time for damping ratio 1 (the paper's design), true K_e and T_VR varied"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  overrides:
    gain_design: {damping_ratio: [1.0], domain: continuous}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {log_range: {start: 0.25, stop: 4.0, num: 9}}
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {log_range: {start: 0.5, stop: 2.0, num: 7}}

robustness_d40:
  description: "The paper's trial-and-error D = 40 N s/m (Fig. 3), true K_e and T_VR varied"
  base: {file: ../fig3_damping_40.yaml, scenario: fig3_damping_40}
  overrides:
    controller: !ModifiedHybridController
      period_s: 0.04
      damping_N_s_per_m: [40.0, 40.0, 40.0]
      position_gain_per_s: [8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334]
  factors:
  - path: environment.stiffness_N_per_m
    log_range: {start: 250.0, stop: 4000.0, num: 9}
  - path: velocity_loop.time_constants_s
    log_range: {start: 0.015, stop: 0.06, num: 7}

robustness_d5:
  description: "The paper's trial-and-error D = 5 N s/m (Fig. 4), true K_e and T_VR varied"
  base: {file: ../fig4_damping_5.yaml, scenario: fig4_damping_5}
  overrides:
    controller: !ModifiedHybridController
      period_s: 0.04
      damping_N_s_per_m: [40.0, 40.0, 5.0]
      position_gain_per_s: [8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334]
  factors:
  - path: environment.stiffness_N_per_m
    log_range: {start: 250.0, stop: 4000.0, num: 9}
  - path: velocity_loop.time_constants_s
    log_range: {start: 0.015, stop: 0.06, num: 7}

robustness_speed_period:
  description: "Second study: approach speed x sample period Ts, D designed at each Ts (nominal K_e, T_VR)"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  factors:
  - path: gain_design.domain
    values: [discrete, continuous]
  - path: controller.period_s
    values: [0.01, 0.02, 0.04, 0.08]
  - path: reference.speed_m_per_s
    values: [0.01, 0.02, 0.03, 0.05, 0.08]

robustness_panda:
  description: "Franka Panda: D designed at Ts for damping ratio 1 from the estimates, true K_e and T_VR varied (5 x 5)"
  base: {file: ../panda_fig5_designed.yaml, scenario: panda_fig5_designed}
  overrides: {duration_s: 3.0}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {log_range: {start: 0.25, stop: 4.0, num: 5}}
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {log_range: {start: 0.5, stop: 2.0, num: 5}}

# Unequal joint dynamics (schema.common.UNEQUAL_T_VR_SPREAD_S: 2x at the base to 0.5x
# at the wrist of 0.03 s), scaled by 0.5x-2x; the controller assumes 0.03 s on every
# joint (K_P and D from that estimate and K_e = 1000 N/m).
robustness_unequal:
  description: "YuMi, unequal true T_VR (the studies' spread x 0.5-2) against an equal estimate, true K_e varied (5 x 5)"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  overrides:
    gain_design: {damping_ratio: [1.0], domain: discrete, time_constants_estimate_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {log_range: {start: 0.25, stop: 4.0, num: 5}}
  - path: velocity_loop.time_constants_s
    values: [[0.03, 0.023811, 0.0188988, 0.015, 0.0119055, 0.00944941, 0.0075], [0.0424264, 0.0336739, 0.026727, 0.0212132, 0.0168369, 0.0133635, 0.0106066], [0.06, 0.047622, 0.0377976, 0.03, 0.023811, 0.0188988, 0.015], [0.0848528, 0.0673477, 0.0534539, 0.0424264, 0.0336739, 0.026727, 0.0212132], [0.12, 0.0952441, 0.0755953, 0.06, 0.047622, 0.0377976, 0.03]]

# Out-of-sample checks of the reduced model (defined after its contact / sample-timing
# fixes of this session, which were found on the sweeps above; predictions committed
# before these Drake runs: docs/figures/robustness/<sweep>_predicted_before_drake.csv).
# The impact itself: plate mass x contact stiffness, with the designed gains on a
# spring 4x softer than the estimate, where whether the plate leaves the tool after the
# impact for longer than contact_separation_s (a second contact phase) hinges on the
# impact's physics.
robustness_plate:
  description: "Out of sample: plate mass x contact stiffness, designed gains, true K_e 0.25x the estimate (5 x 5)"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  overrides:
    environment: !GuidedSpring {stiffness_N_per_m: 250.0}
    gain_design: {stiffness_estimate_N_per_m: [1000.0]}
  factors:
  - path: environment.plate_mass_kg
    log_range: {start: 0.05, stop: 0.4, num: 5}
  - path: environment.contact_stiffness_N_per_m
    log_range: {start: 3.0e4, stop: 3.0e5, num: 5}

# A bouncing law on new axes: D = 20 N s/m (between Fig. 3's 40 and Fig. 4's 5), true
# K_e x approach speed.
robustness_d20_speed:
  description: "Out of sample: D = 20 N s/m, true K_e x approach speed (5 x 5)"
  base: {file: ../fig3_damping_40.yaml, scenario: fig3_damping_40}
  overrides:
    controller: !ModifiedHybridController
      period_s: 0.04
      damping_N_s_per_m: [40.0, 40.0, 20.0]
      position_gain_per_s: [8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334, 8.333333333333334]
  factors:
  - path: environment.stiffness_N_per_m
    log_range: {start: 250.0, stop: 4000.0, num: 5}
  - path: reference.speed_m_per_s
    values: [0.01, 0.02, 0.03, 0.045, 0.06]
