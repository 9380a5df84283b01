# The reduced model against Drake with the admittance and impedance laws
# (docs/reduced_model.md, "The compliant laws"): the shipped designed scenarios of
# scenarios/assembly_guided_spring_compliance.yaml, B designed for the ESTIMATES
# K_e = 1000 N/m and T_VR = 0.03 s (the controller, and the impedance law's Lambda,
# know only those), the plant at the TRUE values 0.25x / 1x / 4x and 0.5x / 1x / 2x.
#
#   hybrid-sim sweep scenarios/sweeps/compliant_model_check.yaml --sweep compliant_admittance \
#       --out results/compliant_admittance
#   PYTHONPATH=$PWD python3 studies/compliant_model_check.py compliant_admittance \
#       --results results/compliant_admittance
# (`hybrid-sim robustness` sets runs against the hybrid laws' a-priori sampled loop, which
# does not cover the compliant laws: it refuses these sweeps and points here.)

compliant_admittance:
  description: "Admittance, M = 1 kg, B designed (sampled, ratio 1): true K_e and T_VR varied"
  base: {file: ../assembly_guided_spring_compliance.yaml,
         scenario: guided_spring_admittance_designed}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {values: [0.25, 1.0, 4.0]}
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {values: [0.5, 1.0, 2.0]}

compliant_impedance:
  description: "Impedance, M = 4.95 kg, K = 1375 N/m, B designed (sampled, ratio 1): true K_e and T_VR varied"
  base: {file: ../assembly_guided_spring_compliance.yaml,
         scenario: guided_spring_impedance_designed}
  factors:
  - pair:
      paths: [gain_design.stiffness_estimate_N_per_m, environment.stiffness_N_per_m]
      value: {values: [1000.0]}
      ratio: {values: [0.25, 1.0, 4.0]}
  - pair:
      paths: [gain_design.time_constants_estimate_s, velocity_loop.time_constants_s]
      value: {values: [0.03]}
      ratio: {values: [0.5, 1.0, 2.0]}
