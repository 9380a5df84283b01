# Free-motion tracking: the YuMi arm follows a straight 5 cm Cartesian move in
# free space under pure position control (no environment). With the ideal
# velocity loop and K_P = T_VR^-1 / 4 the joint loops are critically damped.
free_motion_tracking:
  description: "Free motion: 5 cm move along -z at 0.05 m/s, no contact"
  duration_s: 2.0
  environment: !NoEnvironment {}
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.05
    distance_m: 0.05
    start_delay_s: 0.2
free_motion_tracking_pi_loop:
  description: "Free motion with the realistic PI velocity loop"
  duration_s: 2.0
  velocity_loop: !PiVelocityLoop {}
  environment: !NoEnvironment {}
  reference:
    direction: [0.0, 0.0, -1.0]
    speed_m_per_s: 0.05
    distance_m: 0.05
    start_delay_s: 0.2
