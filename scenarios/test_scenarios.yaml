# Scenarios for the tests: every default, and one example of every option.
Defaults: {}
OneOfEverything:
  description: "One example of every option (not a physical experiment)"
  duration_s: 1.0
  initial_joint_positions_rad: [0.3269, -0.5762, -0.9205, 0.7825, -1.7087, 0.552, 1.0802]
  initial_joint_velocities_rad_per_s: [0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0]
  velocity_loop: !PiVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.025, 0.025, 0.025]
    integral_ratio: 0.1
    torque_limits: true
  controller: !ModifiedHybridController
    period_s: 0.04
    position_gain_per_s: [8.0, 8.0, 8.0, 8.0, 9.0, 9.0, 9.0]
    damping_N_s_per_m: [60.0, 60.0, 150.0]
    damping_N_m_s_per_rad: [5.0, 5.0, 5.0]
    velocity_feedback_linear: [0.0, 0.0, 0.2]
    velocity_feedback_angular: [0.0, 0.0, 0.0]
    feedforward_reference_velocity: true
    force_deadband_N: 0.2
    torque_deadband_N_m: 0.02
    pseudo_inverse: {damping: 0.03, manipulability_threshold: 0.0002}
    null_space: !PostureNullSpace {gain_per_s: 0.5}
    clamp_null_space_to_joint_speed: true
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    release_threshold_N: 0.15
    return_to_position_after_s: 0.3
    desired_force: [-1.0]
  sensor:
    compensate_gravity: true
    compensate_inertia: true
    bias_N: [0.01, 0.0, 0.02]
    bias_N_m: [0.0, 0.0, 0.0]
    noise_std_N: 0.02
    noise_std_N_m: 0.001
    seed: 7
    filter_time_constant_s: 0.005
    sample_period_s: 0.002
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.01
    start_delay_s: 0.05
    start_offset_m: [0.0, 0.0, 0.0]
  environment: !Wall
    gap_m: 0.004
    normal: [0.0, 0.0, 1.0]
    size_m: [0.2, 0.2, 0.02]
    contact_stiffness_N_per_m: 5000.0
    contact_damping_N_s_per_m: 10.0
  gain_design:
    damping_ratio: [1.0]
    stiffness_estimate_N_per_m: [5000.0]
    domain: continuous
  logging: {period_s: 0.004, measured_force: every_sample}
OneOfEverythingFmu:
  description: "The FMU environment with every mapping option (SpringDamperWall, FMI 3.0)"
  duration_s: 1.0
  controller: !ClassicalHybridController
    null_space: !JointLimitNullSpace {margin_rad: 0.3, gain_per_s: 1.0}
  environment: !FmuEnvironment
    fmu_path: fmus/SpringDamperWall_fmi3.fmu
    axis: [0.0, 0.0, -1.0]
    sign: 1.0
    gap_m: 0.004
    position_input: tool_position
    velocity_input: tool_velocity
    force_output: contact_force
    parameters:
    - {name: stiffness, value: 5000.0, unit: N/m}
    # 20 N s/m keeps the explicit 2 ms coupling inside the check's stable
    # region (k < (c / h)(1 - c h / m) = 9.9e3 N/m here; docs/environments.md).
    - {name: damping, value: 20.0, unit: N.s/m}
    stiffness_parameters: [stiffness]
    damping_parameters: [damping]
    communication_step_s: 0.002
OneOfEverythingSerialArm:
  description: "Any serial arm from its model file (the Panda) with every robot option"
  duration_s: 1.0
  robot: !SerialArm
    model_file: franka_panda.urdf
    base_frame: panda_link0
    flange_frame: panda_link8
    sensor_weld: ft_sensor_weld
    tcp_frame: tcp
    home_q: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]
    joint_order: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
                  panda_joint6, panda_joint7]
  initial_posture_optimization:
    objective: slow_pole
    margin_rad: 0.15
    step_rad: 0.02
  velocity_loop: !PiVelocityLoop
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
    integral_ratio: 0.1
    torque_limits: true
  controller: !ModifiedHybridController
    period_s: 0.04
    damping_N_s_per_m: [60.0, 60.0, 150.0]
    null_space: !JointLimitNullSpace {margin_rad: 0.2, gain_per_s: 0.5}
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    desired_force: [-1.0]
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.01
  environment: !Wall
    gap_m: 0.004
    contact_stiffness_N_per_m: 5000.0
    contact_damping_N_s_per_m: 10.0
  gain_design:
    damping_ratio: [1.0]
    domain: discrete

OneOfEverythingAssembly:
  description: "One example of every assembly option: PegInHole (hydroelastic, tilt, offset, chamfer), AssemblyTask with spiral search, assembly metrics, designed impedance gains"
  duration_s: 1.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !ImpedanceController
    period_s: 0.004
    mass_kg: [43.75, 43.75, 43.75]
    stiffness_N_per_m: [12152.0, 12152.0, 12152.0]
    inertia_kg_m2: [0.4375, 0.4375, 0.4375]
    damping_N_m_s_per_rad: [14.583, 14.583, 14.583]
    stiffness_N_m_per_rad: [121.52, 121.52, 121.52]
    force_deadband_N: 0.1
    torque_deadband_N_m: 0.01
  environment: !PegInHole
    peg_side_m: 0.010
    peg_length_m: 0.040
    peg_mass_kg: 0.02
    peg_tip_offset_m: 0.0
    clearance_m: 0.0005
    hole_depth_m: 0.010
    wall_thickness_m: 0.010
    bottom_thickness_m: 0.005
    chamfer_width_m: 0.002
    chamfer_angle_deg: 45.0
    gap_m: 0.004
    lateral_offset_m: [0.0005, -0.0005]
    tilt_rad: [0.005, 0.0]
    contact_model: hydroelastic
    peg_hydroelastic_modulus_Pa: 5.0e6
    hydroelastic_margin_m: 1.0e-5
    hunt_crossley_dissipation_s_per_m: 5.0
    friction_coefficient: 0.2
  task:
    period_s: 0.004
    approach_height_m: 0.003
    approach_speed_m_per_s: 0.02
    descent_speed_m_per_s: 0.005
    contact_threshold_N: 1.0
    insertion_force_N: 5.0
    compliant_directions: [x, y, rx, ry]
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    jam_progress_m: 0.0002
    jam_window_s: 1.0
    contact_timeout_s: 2.0
    spiral_after_s: 0.3
    spiral_pitch_m: 0.001
    spiral_speed_m_per_s: 0.005
    spiral_max_radius_m: 0.004
    spiral_drop_m: 0.0003
    max_force_N: 30.0
    time_limit_s: 6.0
  assembly_metrics:
    target_depth_m: 0.006
    time_limit_s: 6.0
    max_force_N: 30.0
    contact_threshold_N: 0.5
    impact_window_s: 0.1
    jam_window_s: 1.0
    jam_progress_m: 0.0002
    jam_force_N: 2.0
  gain_design:
    damping_ratio: [0.3, 0.3, 0.3]
    domain: discrete
  health:
    penetration_fraction_of_clearance: 0.25
