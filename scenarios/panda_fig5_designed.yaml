# The paper's experiment on the Franka Panda (models/franka_panda.urdf, docs/arms.md),
# beside the YuMi's scenarios/fig5_designed.yaml. Same experiment: the tool moves down in z
# at 0.03 m/s, hits the guided spring (K_e = 1000 N/m) unexpectedly, switches to
# force control in z once |f_z| > 0.3 N and regulates f_d = 0 N, Ts = 0.04 s.
# The Panda's own assumptions (stated, not Franka data):
# - home posture PANDA_HOME_Q = (0, -0.3, 0, -2.2, 0, 1.9, pi/4) rad: the "ready"
#   posture with q6 = q2 - q4 = 1.9 rad, so the tool points straight down; TCP at
#   (0.4635, 0, 0.3678) m;
# - T_VR = 0.03 s on every joint (ideal first-order velocity loop): no figure for the
#   lag of the Panda's joint-velocity interface is available, so the YuMi's value is
#   kept and the two arms differ only in kinematics and inertia; K_P = 1/(4 T_VR).
# Fig. 5: D_z designed for damping ratio 1 on the Panda's own plant at its initial
# posture (1-D discrete rule, docs/gain_design.md): 163.42 N s/m, the same value as
# on the YuMi (equal T_VR). The full loop (docs/full_loop_design.md) predicts
# c = 0.810 and a slow coupled pole z = 0.9714 (-0.726 1/s): the Panda home posture
# couples more than the YuMi's (c = 0.659, -1.414 1/s).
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
