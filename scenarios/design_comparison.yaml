# Continuous vs discrete design of the force damping D_z in simulation
# (docs/gain_design.md, "Comparison in simulation").
# Physical set-up of scenarios/fig5_designed.yaml: the YuMi right arm at its home posture moves
# down in z at 0.03 m/s, hits the guided spring (K_e = 1000 N/m in series with the 1e5 N/m
# contact, 990.1 N/m), switches z to force control once |f_z| > 0.3 N and regulates
# f_d = 0 N; modified scheme, ideal velocity loop T_VR = 0.03 s, controller at Ts = 0.04 s.
# The only difference is D_z, written out (no gain_design block, so nothing is recomputed):
# - design_comparison_continuous: damping ratio 1 in continuous time (the paper's setting),
#   D_z = 4 K_e a = 118.81 N s/m;
# - design_comparison_discrete: damping ratio 1 for the loop sampled at Ts (double real
#   pole), D_z = 163.42 N s/m.
# tests/test_design_simulation.py checks that both numbers are what
# hybrid_systems.analysis.design.design_force_damping computes now.
design_comparison_continuous:
  description: "Design comparison: D_z from the continuous design (zeta = 1), native guided spring"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 118.81188118811882]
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

design_comparison_discrete:
  description: "Design comparison: D_z from the discrete design at Ts (zeta = 1), native guided spring"
  duration_s: 3.0
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 163.41909566880375]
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
