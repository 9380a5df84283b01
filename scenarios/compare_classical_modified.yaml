# The classical scheme (J^+ S_perp J, J^+ S D^-1) beside the modified one
# ((S_perp J)^+, (S J)^+ D^-1) on the paper's experiment: the same arm, loop,
# spring, switch and gains; only the controller variant differs.
# Findings in docs/experiment.md ("Classical beside modified").
fig3_setup_classical:
  description: "Fig. 3 setup (D_z = 40 N s/m), classical scheme"
  duration_s: 3.0
  controller: !ClassicalHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
  contact_switch: {directions: [z], threshold_N: 0.3, release_threshold_N: 0.1,
                   return_to_position_after_s: 0.2, desired_force: [0.0]}
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
fig3_setup_modified:
  description: "Fig. 3 setup (D_z = 40 N s/m), modified scheme"
  duration_s: 3.0
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
  contact_switch: {directions: [z], threshold_N: 0.3, release_threshold_N: 0.1,
                   return_to_position_after_s: 0.2, desired_force: [0.0]}
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
fig5_setup_classical:
  description: "Fig. 5 setup (designed D_z), classical scheme"
  duration_s: 3.0
  controller: !ClassicalHybridController {period_s: 0.04}
  contact_switch: {directions: [z], threshold_N: 0.3, release_threshold_N: 0.1,
                   return_to_position_after_s: 0.2, desired_force: [0.0]}
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
  gain_design: {damping_ratio: [1.0], domain: discrete}
fig5_setup_modified:
  description: "Fig. 5 setup (designed D_z), modified scheme"
  duration_s: 3.0
  controller: !ModifiedHybridController {period_s: 0.04}
  contact_switch: {directions: [z], threshold_N: 0.3, release_threshold_N: 0.1,
                   return_to_position_after_s: 0.2, desired_force: [0.0]}
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
  gain_design: {damping_ratio: [1.0], domain: discrete}
