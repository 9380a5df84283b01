# The paper's experiment, Fig. 3: D = 40 N s/m chosen by trial and error.
# The YuMi right arm moves down in z at 0.03 m/s, hits the guided spring
# (K_e = 1000 N/m) unexpectedly, switches to force control in z once
# |f_z| > 0.3 N and then regulates f_d = 0 N, controller sampled at Ts = 0.04 s.
# Physical choices (T_VR, plate, contact, sensor, switch) are explained in
# docs/experiment.md.
fig3_damping_40_fmu:
  description: "Fig. 3: modified scheme, D_z = 40 N s/m (trial and error), guided-spring FMU (FMI 2.0)"
  duration_s: 3.0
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
  environment: !FmuEnvironment
    fmu_path: fmus/GuidedSpring_fmi2.fmu
    # The same physics as the native guided spring (config.GuidedSpring defaults).
    parameters:
    - {name: spring_stiffness, value: 1000.0, unit: N/m}
    - {name: plate_mass, value: 0.1, unit: kg}
    - {name: guide_damping, value: 0.5, unit: N.s/m}
    - {name: travel, value: 0.03, unit: m}
    - {name: contact_stiffness, value: 100000.0, unit: N/m}
    - {name: contact_damping, value: 100.0, unit: N.s/m}
    # The FMU's stiffness along the axis: the spring in series with the contact
    # (what a gain design uses; never guessed from parameter names).
    stiffness_parameters: [spring_stiffness, contact_stiffness]
    gap_m: 0.005
