# The assembly studies of docs/assembly.md section 5 as sweeps (docs/sweeps.md; the sweep
# engine hybrid_systems/sweep/ is merged from wt-sweep). One sweep per controller: the
# controller class is the base scenario's (gains designed for 1e5 N/m at 4 ms, ratio 0.3).
#   hybrid-sim sweep scenarios/sweeps/sweep_assembly.yaml --sweep assembly_offset_admittance --workers 2
# The same points ran on the wt-asm2 branch, before the engine was merged, through
# studies/assembly_study.py (a loop over run_scenario): the tables of docs/assembly.md.

assembly_offset_admittance:
  description: "Success vs lateral offset (x) at clearances 0.1 and 0.5 mm, admittance controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_admittance_offset_1mm}
  overrides:
    health: {stop_on_violation: false}   # record every check of every point
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025]

assembly_offset_impedance:
  description: "Success vs lateral offset (x) at clearances 0.1 and 0.5 mm, impedance controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_impedance_offset_1mm}
  overrides:
    health: {stop_on_violation: false}   # record every check of every point
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025]

assembly_offset_modified:
  description: "Success vs lateral offset (x) at clearances 0.1 and 0.5 mm, modified controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_hybrid_offset_1mm}
  overrides:
    health: {stop_on_violation: false}   # record every check of every point
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025]

assembly_offset_classical:
  description: "Success vs lateral offset (x) at clearances 0.1 and 0.5 mm, classical controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_classical_offset_1mm}
  overrides:
    health: {stop_on_violation: false}   # record every check of every point
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0, 0.0005, 0.001, 0.0015, 0.002, 0.0025]

assembly_tilt_admittance:
  description: "Success vs fixture tilt about y at clearances 0.1 and 0.5 mm, 12 mm hole, 10 mm target, admittance controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_admittance_offset_1mm}
  overrides:
    duration_s: 8.0
    health: {stop_on_violation: false}
    task: {target_depth_m: 0.010, time_limit_s: 8.0}
    assembly_metrics: {target_depth_m: 0.010, time_limit_s: 8.0}
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0]
  - path: environment.hole_depth_m
    values: [0.012]
  - path: environment.tilt_rad[1]
    values: [0.01, 0.02, 0.03, 0.05]

assembly_tilt_impedance:
  description: "Success vs fixture tilt about y at clearances 0.1 and 0.5 mm, 12 mm hole, 10 mm target, impedance controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_impedance_offset_1mm}
  overrides:
    duration_s: 8.0
    health: {stop_on_violation: false}
    task: {target_depth_m: 0.010, time_limit_s: 8.0}
    assembly_metrics: {target_depth_m: 0.010, time_limit_s: 8.0}
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0]
  - path: environment.hole_depth_m
    values: [0.012]
  - path: environment.tilt_rad[1]
    values: [0.01, 0.02, 0.03, 0.05]

assembly_tilt_modified:
  description: "Success vs fixture tilt about y at clearances 0.1 and 0.5 mm, 12 mm hole, 10 mm target, modified controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_hybrid_offset_1mm}
  overrides:
    duration_s: 8.0
    health: {stop_on_violation: false}
    task: {target_depth_m: 0.010, time_limit_s: 8.0}
    assembly_metrics: {target_depth_m: 0.010, time_limit_s: 8.0}
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0]
  - path: environment.hole_depth_m
    values: [0.012]
  - path: environment.tilt_rad[1]
    values: [0.01, 0.02, 0.03, 0.05]

assembly_tilt_classical:
  description: "Success vs fixture tilt about y at clearances 0.1 and 0.5 mm, 12 mm hole, 10 mm target, classical controller"
  base: {file: ../assembly_peg_in_hole.yaml, scenario: assembly_classical_offset_1mm}
  overrides:
    duration_s: 8.0
    health: {stop_on_violation: false}
    task: {target_depth_m: 0.010, time_limit_s: 8.0}
    assembly_metrics: {target_depth_m: 0.010, time_limit_s: 8.0}
  factors:
  - path: environment.clearance_m
    values: [0.0001, 0.0005]
  - path: environment.lateral_offset_m[0]
    values: [0.0]
  - path: environment.hole_depth_m
    values: [0.012]
  - path: environment.tilt_rad[1]
    values: [0.01, 0.02, 0.03, 0.05]
