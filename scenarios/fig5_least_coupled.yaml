# The paper's Fig. 5 experiment on the YuMi right arm (scenarios/fig5_designed.yaml),
# started from the least-coupled posture through the SAME TCP pose: on resolution
# the initial posture is replaced by the point of the self-motion (7 joints, 6 task
# rows) that minimizes the coupling c = J_f J_p^+ J_p J_f^+, inside the joint limits
# less 0.1 rad (docs/full_loop_design.md, section 6); scenario_resolved.yaml holds the
# posture. Predicted: c 0.659 -> 0.5145, slow coupled pole -1.414 -> -2.21 1/s with the
# same designed D; the reference is fig5_designed (home posture).
fig5_least_coupled:
  description: "Fig. 5 (YuMi) from the least-coupled posture through the home TCP pose"
  duration_s: 3.0
  initial_posture_optimization:
    objective: coupling
    margin_rad: 0.1
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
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
