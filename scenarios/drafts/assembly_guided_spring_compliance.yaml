# DRAFT (loadable once the controller union holds AdmittanceController and
# ImpedanceController): the paper's guided-spring experiment (scenarios/fig5_designed.yaml)
# with the admittance and impedance controllers at their designed gains
# (docs/compliance_controllers.md; critical damping of the sampled loop, K_e = 1000 N/m,
# T_VR = 0.03 s, Ts = 0.04 s). The guided spring here is the native one in series with
# the 1e5 N/m contact (990.1 N/m): the designs below are within 0.5 % of those for 990 N/m.
# Measured in the applied-force rig of tests/test_admittance.py (docs/compliance_controllers.md
# section 4): one contact, no rebound, 1.44 N peak, 0.014 mm sideways.
guided_spring_admittance_designed:
  description: "Fig. 5 experiment, admittance: M = 1 kg, B = 165.2 N s/m (sampled critical)"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !AdmittanceController
    period_s: 0.04
    mass_kg: [1.0, 1.0, 1.0]
    damping_N_s_per_m: [165.2, 165.2, 165.2]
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
guided_spring_impedance_designed:
  description: "Fig. 5 experiment, impedance: M = 4.95 kg (= T_VR B), B = 165 N s/m, K = 1375 N/m"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ImpedanceController
    period_s: 0.04
    mass_kg: [4.95, 4.95, 4.95]
    damping_N_s_per_m: [165.0, 165.0, 165.0]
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
guided_spring_impedance_trial_and_error:
  description: "Fig. 4 analogue: impedance with B = 40 N s/m (natural mass 1.2 kg): bounces"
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
