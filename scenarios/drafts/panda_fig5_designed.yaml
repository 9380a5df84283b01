# (Kept in scenarios/drafts/ until the wiring lands: tests/test_scenario.py and
# tests/test_cli.py load every scenarios/*.yaml. Move it to scenarios/ with the wiring,
# and write its diagrams: hybrid-sim diagram scenarios/panda_fig5_designed.yaml --all.)
# DRAFT: runs once the lead has added `robot: !SerialArm {...}` to the scenario
# schema and the station builds a SerialArm (see docs/arms.md, "Wiring").
# The paper's Fig. 5 experiment on the Franka Panda (models/franka_panda.urdf):
# tool straight down at the Panda home posture (TCP at (0.4635, 0, 0.3678) m),
# approach down at 0.03 m/s onto the guided spring (K_e = 1000 N/m), switch to
# force control in z at |f_z| > 0.3 N, f_d = 0, Ts = 0.04 s, D_z from the 1-D
# discrete design (163.4 N s/m, the same as on the YuMi: equal T_VR, so a = T).
# Predicted by hybrid_systems.analysis.full_loop: c = 0.810, slow pole
# z = 0.9714 (-0.726 1/s): the Panda home posture couples more than the YuMi's.
panda_fig5_designed:
  description: "Fig. 5 on the Franka Panda: modified scheme, D_z designed for damping ratio 1"
  duration_s: 4.0
  robot: !SerialArm
    model_file: franka_panda.urdf
    base_frame: panda_link0
    flange_frame: panda_link8
    sensor_weld: ft_sensor_weld
    tcp_frame: tcp
    home_q: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]
    joint_order: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
                  panda_joint6, panda_joint7]
  initial_joint_positions_rad: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]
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
# The same TCP pose from the least-coupled posture on the Panda's self-motion
# (hybrid_systems.analysis.redundancy.optimize_self_motion): c = 0.657,
# predicted slow pole -1.424 1/s with the same D.
panda_fig5_least_coupled:
  description: "Fig. 5 on the Panda from the least-coupled posture through the same TCP pose"
  duration_s: 4.0
  robot: !SerialArm
    model_file: franka_panda.urdf
    base_frame: panda_link0
    flange_frame: panda_link8
    sensor_weld: ft_sensor_weld
    tcp_frame: tcp
    home_q: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]
  initial_joint_positions_rad: [-1.673292700631, -1.227187922203, 1.044196563433,
                                -2.103008747498, 0.993273253865, 1.331710080293,
                                -0.014121164717]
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
# Least-coupled posture plus the full-loop design with velocity feedback P = 0.5:
# D_z = 46.08 N s/m is the fastest D whose poles keep damping ratio >= 0.564
# (what the 1-D design delivers at the YuMi home); predicted slow pole -2.49 1/s.
panda_fig5_full_loop_design:
  description: "Fig. 5 on the Panda: least-coupled posture, P = 0.5, D_z from the full-loop design"
  duration_s: 4.0
  robot: !SerialArm
    model_file: franka_panda.urdf
    base_frame: panda_link0
    flange_frame: panda_link8
    sensor_weld: ft_sensor_weld
    tcp_frame: tcp
    home_q: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]
  initial_joint_positions_rad: [-1.673292700631, -1.227187922203, 1.044196563433,
                                -2.103008747498, 0.993273253865, 1.331710080293,
                                -0.014121164717]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [40.0, 40.0, 46.078]
    velocity_feedback_linear: [0.0, 0.0, 0.5]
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
