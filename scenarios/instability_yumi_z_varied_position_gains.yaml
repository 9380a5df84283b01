# yumi_right_instability_z_varied_position_gains: equal T_VR, wrist gains lower than the base gains.
# Free motion with a fixed selection: z force-controlled from the start
# (contact_switch.initial_force_controlled), no environment, so f = f_d = 0 and the
# position part alone acts: the error dynamics of eq. (8) (classical) and eq. (13)
# (modified). Posture, K_P and T_VR are those of
# hybrid_systems.analysis.instability.instability_cases() (found by
# search_instability(seed=7, N=10000, min_singular_value=0.03, margin 0.3 rad));
# tests/test_instability_simulation.py checks that they still are.
# Analysis (docs/analysis.md): classical max Re = +7.03 1/s (unstable),
# modified -4.65 1/s; with the controller sampled at Ts = 0.04 s
# the spectral radii are > 1 (classical) and < 1 (modified).
# The run starts at rest at the posture (the reference holds its TCP pose) with a
# 1.0e-05 rad/s joint-velocity perturbation. Use
# hybrid_systems.analysis.simulated.free_motion_growth to start it consistently in the
# velocity loop as well (the runner writes it into the plant only: a kick the servo absorbs).
# The *_ts_2ms variants sample the controller at 2 ms to compare with the continuous
# eigenvalues of eqs. (8)/(13).

yumi_right_instability_z_varied_position_gains_classical:
  description: "yumi_right_instability_z_varied_position_gains: classical scheme, free motion, fixed S = z, Ts = 0.04 s"
  duration_s: 1.5
  robot: !YumiRightArm {}
  initial_joint_positions_rad: [0.61, -0.179, -2.508, 0.0509, -3.8121, 0.0814, -0.8538]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ClassicalHybridController
    period_s: 0.04
    task_directions: [rx, ry, rz, x, y, z]
    position_gain_per_s: [8.33, 8.33, 6.0, 6.0, 4.0, 4.0, 4.0]
  contact_switch:
    directions: [z]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

yumi_right_instability_z_varied_position_gains_modified:
  description: "yumi_right_instability_z_varied_position_gains: modified scheme, free motion, fixed S = z, Ts = 0.04 s"
  duration_s: 1.5
  robot: !YumiRightArm {}
  initial_joint_positions_rad: [0.61, -0.179, -2.508, 0.0509, -3.8121, 0.0814, -0.8538]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
    period_s: 0.04
    task_directions: [rx, ry, rz, x, y, z]
    position_gain_per_s: [8.33, 8.33, 6.0, 6.0, 4.0, 4.0, 4.0]
  contact_switch:
    directions: [z]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

yumi_right_instability_z_varied_position_gains_classical_ts_2ms:
  description: "yumi_right_instability_z_varied_position_gains: classical scheme, free motion, fixed S = z, Ts = 0.002 s"
  duration_s: 1.5
  robot: !YumiRightArm {}
  initial_joint_positions_rad: [0.61, -0.179, -2.508, 0.0509, -3.8121, 0.0814, -0.8538]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ClassicalHybridController
    period_s: 0.002
    task_directions: [rx, ry, rz, x, y, z]
    position_gain_per_s: [8.33, 8.33, 6.0, 6.0, 4.0, 4.0, 4.0]
  contact_switch:
    directions: [z]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

yumi_right_instability_z_varied_position_gains_modified_ts_2ms:
  description: "yumi_right_instability_z_varied_position_gains: modified scheme, free motion, fixed S = z, Ts = 0.002 s"
  duration_s: 1.5
  robot: !YumiRightArm {}
  initial_joint_positions_rad: [0.61, -0.179, -2.508, 0.0509, -3.8121, 0.0814, -0.8538]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller: !ModifiedHybridController
    period_s: 0.002
    task_directions: [rx, ry, rz, x, y, z]
    position_gain_per_s: [8.33, 8.33, 6.0, 6.0, 4.0, 4.0, 4.0]
  contact_switch:
    directions: [z]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}
