# planar3_instability_elbow_down: classical unstable elbow down; the mirrored elbow-up posture is stable.
# Free motion with a fixed selection: x force-controlled from the start
# (contact_switch.initial_force_controlled), no environment, so f = f_d = 0 and the
# position part alone acts: the error dynamics of eq. (8) (classical) and eq. (13)
# (modified). Posture, K_P and T_VR are those of
# hybrid_systems.analysis.instability.instability_cases() (found by
# search_instability(seed=11, N=40000, min_singular_value=0.1));
# tests/test_instability_simulation.py checks that they still are.
# Analysis (docs/analysis.md): classical max Re = +2.49 1/s (unstable),
# modified -10.72 1/s; with the controller sampled at Ts = 0.04 s
# the spectral radii are > 1 (classical) and < 1 (modified).
# The run starts at rest at the posture (the reference holds its TCP pose) with a
# 1.0e-05 rad/s joint-velocity perturbation. Use
# hybrid_systems.analysis.simulated.free_motion_growth to start it consistently in the
# velocity loop as well (the runner writes it into the plant only: a kick the servo absorbs).
# Joint servo: the default stiffness (bandwidth 100 / T_VR,i) makes Drake's SAP solver fail to
# converge on this light arm once the motion has decayed to ~1e-8 rad/s (the modified run stops at
# t ~ 0.5 s), so the servo here has bandwidth 30 / T_VR,i, critically damped:
# K = M_ii (30 / T_VR,i)^2, B = 2 M_ii (30 / T_VR,i), M_ii the diagonal of the mass matrix at the
# posture (tests/test_instability_simulation.py recomputes them). It still follows the lag
# of eq. (6) to a fraction of a percent. Even so SAP stops converging once the decaying
# modified runs fall below ~1e-10 rad/s, so those start from 1e-3 rad/s and last 1 s
# (still well inside the linear range: the joints move < 1e-4 rad).
# The *_ts_2ms variants sample the controller at 2 ms to compare with the continuous
# eigenvalues of eqs. (8)/(13).

planar3_instability_elbow_down_classical:
  description: "planar3_instability_elbow_down: classical scheme, free motion, fixed S = x, Ts = 0.04 s"
  duration_s: 2.0
  robot: !PlanarArm
    link_lengths_m: [0.4, 0.3, 0.2]
    link_masses_kg: [1.0, 0.8, 0.5]
  initial_joint_positions_rad: [0.4858, 0.3482, 0.2349]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.05, 0.03, 0.02]
    # Servo bandwidth 30 / T_VR,i instead of the default 100 / T_VR,i (see the header).
    servo_stiffness_N_m_per_rad: [217020.25, 104972.8, 15112.5]
    servo_damping_N_m_s_per_rad: [723.4008, 209.9456, 20.15]
  controller: !ClassicalHybridController
    period_s: 0.04
    task_directions: [x, y]
    position_gain_per_s: [5.0, 8.333333333333334, 12.5]
  contact_switch:
    directions: [x]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

planar3_instability_elbow_down_modified:
  description: "planar3_instability_elbow_down: modified scheme, free motion, fixed S = x, Ts = 0.04 s"
  duration_s: 1.0
  robot: !PlanarArm
    link_lengths_m: [0.4, 0.3, 0.2]
    link_masses_kg: [1.0, 0.8, 0.5]
  initial_joint_positions_rad: [0.4858, 0.3482, 0.2349]
  # Larger than the classical runs' 1e-5 rad/s and a shorter run: see the header.
  initial_joint_velocities_rad_per_s: [1.0e-03, -1.0e-03, 1.0e-03]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.05, 0.03, 0.02]
    # Servo bandwidth 30 / T_VR,i instead of the default 100 / T_VR,i (see the header).
    servo_stiffness_N_m_per_rad: [217020.25, 104972.8, 15112.5]
    servo_damping_N_m_s_per_rad: [723.4008, 209.9456, 20.15]
  controller: !ModifiedHybridController
    period_s: 0.04
    task_directions: [x, y]
    position_gain_per_s: [5.0, 8.333333333333334, 12.5]
  contact_switch:
    directions: [x]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

planar3_instability_elbow_down_classical_ts_2ms:
  description: "planar3_instability_elbow_down: classical scheme, free motion, fixed S = x, Ts = 0.002 s"
  duration_s: 2.0
  robot: !PlanarArm
    link_lengths_m: [0.4, 0.3, 0.2]
    link_masses_kg: [1.0, 0.8, 0.5]
  initial_joint_positions_rad: [0.4858, 0.3482, 0.2349]
  initial_joint_velocities_rad_per_s: [1.0e-05, -1.0e-05, 1.0e-05]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.05, 0.03, 0.02]
    # Servo bandwidth 30 / T_VR,i instead of the default 100 / T_VR,i (see the header).
    servo_stiffness_N_m_per_rad: [217020.25, 104972.8, 15112.5]
    servo_damping_N_m_s_per_rad: [723.4008, 209.9456, 20.15]
  controller: !ClassicalHybridController
    period_s: 0.002
    task_directions: [x, y]
    position_gain_per_s: [5.0, 8.333333333333334, 12.5]
  contact_switch:
    directions: [x]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}

planar3_instability_elbow_down_modified_ts_2ms:
  description: "planar3_instability_elbow_down: modified scheme, free motion, fixed S = x, Ts = 0.002 s"
  duration_s: 1.0
  robot: !PlanarArm
    link_lengths_m: [0.4, 0.3, 0.2]
    link_masses_kg: [1.0, 0.8, 0.5]
  initial_joint_positions_rad: [0.4858, 0.3482, 0.2349]
  # Larger than the classical runs' 1e-5 rad/s and a shorter run: see the header.
  initial_joint_velocities_rad_per_s: [1.0e-03, -1.0e-03, 1.0e-03]
  velocity_loop: !IdealVelocityLoop
    time_constants_s: [0.05, 0.03, 0.02]
    # Servo bandwidth 30 / T_VR,i instead of the default 100 / T_VR,i (see the header).
    servo_stiffness_N_m_per_rad: [217020.25, 104972.8, 15112.5]
    servo_damping_N_m_s_per_rad: [723.4008, 209.9456, 20.15]
  controller: !ModifiedHybridController
    period_s: 0.002
    task_directions: [x, y]
    position_gain_per_s: [5.0, 8.333333333333334, 12.5]
  contact_switch:
    directions: [x]
    desired_force: [0.0]
    initial_force_controlled: true
  reference:
    distance_m: 0.0
  environment: !NoEnvironment {}
