# The paper's Fig. 5 experiment with the decoupled hybrid controller
# (docs/decoupled_controller.md): the modified scheme's position part, the
# force correction through (J_f N_p)^+ so that it never moves a
# position-controlled row. D_z designed for a damping ratio of 1 at Ts on the
# decoupled force map. With equal joints the force settles with the designed
# double pole (0.684 s, against 1.92 s for the modified scheme's coupled
# tail); fig5_decoupled_unequal runs the same on the assumed unequal joint
# dynamics (schema.common.UNEQUAL_T_VR_SPREAD_S, an assumption, not a YuMi
# figure), where the gains are designed on the true per-joint T_VR.
fig5_decoupled:
  description: "Fig. 5: decoupled scheme, D_z designed for damping ratio 1, native guided spring"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !DecoupledHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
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

fig5_decoupled_unequal:
  description: "Fig. 5: decoupled scheme on unequal joint dynamics (0.5x-2x of 0.03 s, assumed)"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.06, 0.047622031559045985, 0.037797631496846194, 0.03, 0.023811015779522993, 0.018898815748423097, 0.015]
  controller: !DecoupledHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 40.0]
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
