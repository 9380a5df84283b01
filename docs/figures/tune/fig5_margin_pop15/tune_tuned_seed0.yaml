tune_tuned:
  description: 'Fig. 5: modified scheme, D_z designed for damping ratio 1, native
    guided spring'
  duration_s: 6.0
  robot: {}
  initial_joint_positions_rad: [0.3269, -0.5762, -0.9205, 0.7825, -1.7087, 0.552,
    1.0802]
  plant:
    time_step: 0.001
    use_sampled_output_ports: true
    penetration_allowance: 0.0005
    stiction_tolerance: 0.0001
    contact_model: point
    discrete_contact_approximation: sap
    sap_near_rigid_threshold: 1.0
    contact_surface_representation: polygon
    adjacent_bodies_collision_filters: true
  simulator:
    integration_scheme: runge_kutta3
    max_step_size: 0.1
    accuracy: 0.0001
    use_error_control: true
    start_time: 0.0
    target_realtime_rate: 0.0
    publish_every_time_step: false
  velocity_loop:
    time_constants_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]
  controller:
    period_s: 0.04
    task_directions: [rx, ry, rz, x, y, z]
    tcp_frame: tcp
    task_frame: world
    position_gain_per_s: [3.640746476570885, 3.640746476570885, 3.640746476570885,
      3.640746476570885, 3.640746476570885, 3.640746476570885, 3.640746476570885]
    damping_N_s_per_m: [40.0, 40.0, 118.74389386840036]
    damping_N_m_s_per_rad: [4.0, 4.0, 4.0]
    feedforward_reference_velocity: false
    force_deadband_N: 0.3
    torque_deadband_N_m: 0.03
    pseudo_inverse:
      damping: 0.02
      manipulability_threshold: 0.0001
    null_space: {}
    clamp_null_space_to_joint_speed: false
    implementation: {}
    velocity_feedback_linear: [0.0, 0.0, 0.47823648536209107]
    velocity_feedback_angular: [0.0, 0.0, 0.0]
  contact_switch:
    directions: [z]
    threshold_N: 0.3
    threshold_N_m: 0.05
    release_threshold_N: 0.1
    return_to_position_after_s: 0.2
    desired_force: [0.0]
    initial_force_controlled: false
  sensor:
    compensate_gravity: true
    compensate_inertia: true
    bias_N: [0.0, 0.0, 0.0]
    bias_N_m: [0.0, 0.0, 0.0]
    noise_std_N: 0.0
    noise_std_N_m: 0.0
    seed: 0
    filter_time_constant_s: 0.0
    sample_period_s: 0.001
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.03
    distance_m: 0.008
    start_delay_s: 0.0
    start_offset_m: [0.0, 0.0, 0.0]
  environment:
    stiffness_N_per_m: 1000.0
    plate_mass_kg: 0.1
    guide_damping_N_s_per_m: 0.5
    travel_m: 0.03
    gap_m: 0.005
    plate_size_m: [0.08, 0.08, 0.01]
    contact_stiffness_N_per_m: 100000.0
    contact_damping_N_s_per_m: 100.0
    friction_coefficient: 0.0
  logging:
    period_s: 0.004
    measured_force: controller_samples
  health:
    enabled: true
    stop_on_violation: true
    velocity_tracking_margin: 3.0
    velocity_tracking_floor_rad_per_s: 0.002
    penetration_fraction_of_travel: 0.1
    penetration_fraction_of_clearance: 0.25
    default_travel_m: 0.03
    max_tcp_speed_m_per_s: 1.5
    adhesion_tolerance_N: 0.05
    passivity_tolerance_J: 1.0e-05
    passivity_relative_tolerance: 0.1
