# The posture null space in the reduced model against Drake (docs/reduced_model.md,
# "The null-space posture"): the Fig. 5 run with zeta = k (q_rest - q) toward a rest
# posture 0.3 rad away at joint 3, with equal T_VR and with the studies' unequal spread
# (schema.common.UNEQUAL_T_VR_SPREAD_S, against the equal 0.03 s estimate). With unequal
# lags the null-space command (I - J^+ J) zeta is no longer in the null space of the
# motion the joints make, so it leaks into the task space and into the contact force.
#
#   hybrid-sim sweep scenarios/sweeps/null_space_model_check.yaml --workers 1
#   PYTHONPATH=$PWD python3 studies/compliant_model_check.py null_space_posture \
#       --results results/null_space_posture

null_space_posture:
  description: "Fig. 5, posture null space (q_rest 0.3 rad off at joint 3), gain x T_VR x K_e"
  base: {file: ../fig5_designed.yaml, scenario: fig5_designed}
  overrides:
    duration_s: 3.0
    controller: !ModifiedHybridController
      period_s: 0.04
      damping_N_s_per_m: [40.0, 40.0, 40.0]
      null_space: !PostureNullSpace
        q_rest_rad: [0.3269, -0.5762, -0.6205, 0.7825, -1.7087, 0.552, 1.0802]
        gain_per_s: 1.0
    gain_design: {damping_ratio: [1.0], domain: discrete,
                  time_constants_estimate_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}
  factors:
  - path: controller.null_space.gain_per_s
    values: [0.5, 2.0]
  - path: velocity_loop.time_constants_s
    values: [[0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03],
             [0.06, 0.047622, 0.037798, 0.03, 0.023811, 0.018899, 0.015]]
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {values: [1.0, 4.0]}
