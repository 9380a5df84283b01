# Peg-in-hole scenarios for the controller comparison of docs/assembly.md: the
# PegInHole environment (native Drake model), the AssemblyTask sequence in place of the
# reference and the contact switch, and the four controllers on the same ports.
# Gains: designed for the contact stiffness 1e5 N/m at Ts = 4 ms, damping ratio 0.3
# (docs/compliance_controllers.md section 3): admittance force rows B = 1460.4 N s/m
# (M = 1 kg); hybrid D = 1458.3 N s/m; impedance with the natural mass M = T_VR B =
# 43.75 kg, B = 1458.3 N s/m, K = B / (4 T_VR) = 12152 N/m.
# Measured: docs/assembly.md (metrics.json holds the assembly metrics under `assembly`).
assembly_admittance_offset_1mm:
  description: "Chamfered hole 1 mm off its nominal position, admittance (Remark 3)"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !AdmittanceController
    period_s: 0.004
    selected_axes: []
    mass_kg: [1.0, 1.0, 1.0]
    damping_N_s_per_m: [1460.4, 1460.4, 1460.4]
    force_deadband_N: 0.0
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    chamfer_angle_deg: 45.0
    lateral_offset_m: [0.001, 0.0]
    tilt_rad: [0.0, 0.0]
    gap_m: 0.004
    contact_model: point
  task:
    period_s: 0.004
    insertion_force_N: 5.0
    compliant_directions: [x, y]
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    contact_timeout_s: 2.0
    time_limit_s: 6.0
  assembly_metrics:
    target_depth_m: 0.006
    time_limit_s: 6.0
    max_force_N: 30.0
assembly_impedance_offset_1mm:
  description: "Chamfered hole 1 mm off its nominal position, impedance at the velocity interface"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !ImpedanceController
    period_s: 0.004
    mass_kg: [43.75, 43.75, 43.75]
    damping_N_s_per_m: [1458.3, 1458.3, 1458.3]
    stiffness_N_per_m: [12152.0, 12152.0, 12152.0]
    inertia_kg_m2: [0.4375, 0.4375, 0.4375]
    damping_N_m_s_per_rad: [14.583, 14.583, 14.583]
    stiffness_N_m_per_rad: [121.52, 121.52, 121.52]
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    lateral_offset_m: [0.001, 0.0]
    gap_m: 0.004
  task:
    period_s: 0.004
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    contact_timeout_s: 2.0
    time_limit_s: 6.0
  assembly_metrics: {target_depth_m: 0.006, time_limit_s: 6.0}
assembly_hybrid_offset_1mm:
  description: "Chamfered hole 1 mm off its nominal position, the paper's modified scheme"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !ModifiedHybridController
    period_s: 0.004
    damping_N_s_per_m: [1458.3, 1458.3, 1458.3]
    damping_N_m_s_per_rad: [14.583, 14.583, 14.583]
    force_deadband_N: 0.0
    torque_deadband_N_m: 0.0
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    lateral_offset_m: [0.001, 0.0]
    gap_m: 0.004
  task:
    period_s: 0.004
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    contact_timeout_s: 2.0
    time_limit_s: 6.0
  assembly_metrics: {target_depth_m: 0.006, time_limit_s: 6.0}
assembly_admittance_hydroelastic_tilted:
  description: "Hydroelastic contact (compliant peg, rigid fixture), fixture 1 mm off and tilted 0.01 rad"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !AdmittanceController
    period_s: 0.004
    selected_axes: []
    damping_N_s_per_m: [1460.4, 1460.4, 1460.4]
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    # 1 mm off as the other cells, so the peg lands on the chamfer: centred, the
    # 0.01 rad tilt (0.06 mm over the 6 mm target) fits the 0.15 mm per side and
    # the peg touched nothing (no contact history: not a success, docs/assembly.md 3).
    lateral_offset_m: [0.001, 0.0]
    gap_m: 0.004
    tilt_rad: [0.01, 0.0]
    contact_model: hydroelastic
    peg_hydroelastic_modulus_Pa: 5.0e6
    hydroelastic_margin_m: 1.0e-5
  task:
    period_s: 0.004
    compliant_directions: [x, y, rx, ry]
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    time_limit_s: 6.0
  assembly_metrics: {target_depth_m: 0.006, time_limit_s: 6.0}
assembly_admittance_spiral_2p5mm:
  description: "2.5 mm off, beyond the funnel's reach: spiral search after 0.3 s of contact"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !AdmittanceController
    period_s: 0.004
    selected_axes: []
    damping_N_s_per_m: [1460.4, 1460.4, 1460.4]
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    lateral_offset_m: [0.0025, 0.0]
    gap_m: 0.004
  task:
    period_s: 0.004
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    spiral_after_s: 0.3
    spiral_pitch_m: 0.001
    spiral_speed_m_per_s: 0.005
    spiral_max_radius_m: 0.004
    contact_timeout_s: 4.0
    time_limit_s: 8.0
  assembly_metrics: {target_depth_m: 0.006, time_limit_s: 8.0}
assembly_classical_offset_1mm:
  description: "Chamfered hole 1 mm off its nominal position, classical hybrid (Craig-Raibert)"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !ClassicalHybridController
    period_s: 0.004
    damping_N_s_per_m: [1458.3, 1458.3, 1458.3]
    damping_N_m_s_per_rad: [14.583, 14.583, 14.583]
    force_deadband_N: 0.0
    torque_deadband_N_m: 0.0
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    lateral_offset_m: [0.001, 0.0]
    gap_m: 0.004
  task:
    period_s: 0.004
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    contact_timeout_s: 2.0
    time_limit_s: 6.0
  assembly_metrics: {target_depth_m: 0.006, time_limit_s: 6.0}
assembly_admittance_designed_offset_1mm:
  description: "As assembly_admittance_offset_1mm, B designed here (x, y, z force rows, ratio 0.3, 1e5 N/m)"
  duration_s: 6.0
  velocity_loop: !IdealVelocityLoop {}
  controller: !AdmittanceController
    period_s: 0.004
    selected_axes: []
    mass_kg: [1.0, 1.0, 1.0]
  environment: !PegInHole
    clearance_m: 0.0003
    hole_depth_m: 0.010
    chamfer_width_m: 0.002
    lateral_offset_m: [0.001, 0.0]
    gap_m: 0.004
  task:
    period_s: 0.004
    entry_depth_m: 0.0025
    target_depth_m: 0.006
    contact_timeout_s: 2.0
    time_limit_s: 6.0
  gain_design:
    damping_ratio: [0.3, 0.3, 0.3]
    domain: discrete
