"""The paper's analysis as tools: kinematics, free-motion linearization (eqs. 7-13),
the bounds (eqs. 14-25), the energy audit (eq. 26), the gain design, reports.

Pure NumPy/SciPy; Drake is used only for M(q) (``bounds.yumi_mass_matrix``).
See docs/analysis.md and docs/gain_design.md.
"""

import importlib
import pkgutil

# Each name and the submodule that defines it. The submodules load when a name is
# first used (PEP 562): the run path imports analysis.design alone, and should not
# pay for the reports' and the energy audit's imports.
_EXPORTS = {
    "alpha_1_range": "bounds", "alpha_2_bound": "bounds", "check_gains": "bounds",
    "lyapunov_check": "bounds", "yumi_mass_matrix": "bounds",
    "DesignResult": "design", "compare_designs": "design", "design_force_damping": "design",
    "energy_audit": "energy", "external_joint_torques": "energy",
    "instability_cases": "instability", "search_instability": "instability",
    "planar_jacobian": "kinematics", "tcp_jacobian": "kinematics",
    "free_motion_eigenvalues": "linearization", "free_motion_matrix": "linearization",
    "joint_grid_map": "linearization", "max_real_part": "linearization",
    "scan_postures": "linearization",
    "analysis_report": "report", "analyze": "report",
}
_SUBMODULES = {m.name for m in pkgutil.iter_modules(__path__)}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS) | _SUBMODULES)
