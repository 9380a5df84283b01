"""The paper's analysis as tools: kinematics, free-motion linearization (eqs. 7-13),
the bounds (eqs. 14-25), the energy audit (eq. 26), the gain design, reports.

Pure NumPy/SciPy; Drake is used only for M(q) (``bounds.yumi_mass_matrix``).
See docs/analysis.md and docs/gain_design.md.
"""

from hybrid_systems.analysis.bounds import (
    alpha_1_range,
    alpha_2_bound,
    check_gains,
    lyapunov_check,
    yumi_mass_matrix,
)
from hybrid_systems.analysis.design import DesignResult, compare_designs, design_force_damping
from hybrid_systems.analysis.energy import energy_audit, external_joint_torques
from hybrid_systems.analysis.instability import instability_cases, search_instability
from hybrid_systems.analysis.kinematics import planar_jacobian, tcp_jacobian
from hybrid_systems.analysis.linearization import (
    free_motion_eigenvalues,
    free_motion_matrix,
    joint_grid_map,
    max_real_part,
    scan_postures,
)
from hybrid_systems.analysis.report import analysis_report, analyze

__all__ = [
    "alpha_1_range", "alpha_2_bound", "check_gains", "lyapunov_check", "yumi_mass_matrix",
    "DesignResult", "compare_designs", "design_force_damping",
    "energy_audit", "external_joint_torques",
    "instability_cases", "search_instability",
    "planar_jacobian", "tcp_jacobian",
    "free_motion_eigenvalues", "free_motion_matrix", "joint_grid_map", "max_real_part",
    "scan_postures",
    "analysis_report", "analyze",
]
