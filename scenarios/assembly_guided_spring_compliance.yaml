# The paper's guided-spring experiment (scenarios/fig5_designed.yaml: same rig, reference,
# switch and spring) with the admittance and impedance controllers, each with the gain
# its own design rule gives (docs/compliance_controllers.md sections 1.2 and 2.1: the
# least-damped pole of the sampled force row at damping ratio 1, K_e from the
# environment: the 1000 N/m spring in series with the 1e5 N/m contact, 990.1 N/m),
# beside the classical hybrid scheme with its own D design, and the trial-and-error
# B = 40 N s/m (the analogue of Fig. 3, D = 40). Results: docs/assembly.md section 5.
guided_spring_admittance_designed:
  description: "Fig. 5 experiment, admittance: M = 1 kg, B designed (sampled, ratio 1)"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !AdmittanceController
    period_s: 0.04
    mass_kg: [1.0, 1.0, 1.0]
    stiffness_N_per_m: [500.0, 500.0, 500.0]
    force_deadband_N: 0.3
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.008
  environment: !GuidedSpring
    stiffness_N_per_m: 1000.0
    gap_m: 0.005
  gain_design:
    damping_ratio: [1.0]
    domain: discrete
guided_spring_impedance_designed:
  description: "Fig. 5 experiment, impedance: M = 4.95 kg, B designed (sampled, ratio 1), K = 1375 N/m"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ImpedanceController
    period_s: 0.04
    mass_kg: [4.95, 4.95, 4.95]
    stiffness_N_per_m: [1375.0, 1375.0, 1375.0]
    force_deadband_N: 0.3
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.008
  environment: !GuidedSpring
    stiffness_N_per_m: 1000.0
    gap_m: 0.005
  gain_design:
    damping_ratio: [1.0]
    domain: discrete
guided_spring_impedance_trial_and_error:
  description: "Fig. 3 analogue (D = 40): impedance with B = 40 N s/m (natural mass 1.2 kg), trial and error"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !ImpedanceController
    period_s: 0.04
    mass_kg: [1.2, 1.2, 1.2]
    damping_N_s_per_m: [40.0, 40.0, 40.0]
    stiffness_N_per_m: [333.3, 333.3, 333.3]
    force_deadband_N: 0.3
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
guided_spring_admittance_trial_and_error:
  description: "Fig. 3 analogue (D = 40): admittance with B = 40 N s/m, M = 1 kg, trial and error"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !AdmittanceController
    period_s: 0.04
    mass_kg: [1.0, 1.0, 1.0]
    damping_N_s_per_m: [40.0, 40.0, 40.0]
    force_deadband_N: 0.3
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
guided_spring_classical_designed:
  description: "Fig. 5 experiment, classical hybrid scheme, D_z designed (sampled, ratio 1)"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ClassicalHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
  reference: {direction: [0.0, 0.0, -1.0], speed_m_per_s: 0.03, distance_m: 0.008}
  environment: !GuidedSpring {stiffness_N_per_m: 1000.0, gap_m: 0.005}
  gain_design:
    damping_ratio: [1.0]
    domain: discrete
