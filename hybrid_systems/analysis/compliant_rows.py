"""Sampled stability of the admittance / impedance rows at Ts (pure NumPy).

With equal joint time constants ``J J^+ = I`` decouples the Cartesian rows of
both laws (docs/compliance_controllers.md sections 1 and 2), so each task row
is its own closed loop: the law's virtual dynamics (admittance: the exact ZOH
of ``M e'' + B e' + K e = f_e``; impedance: the command that imposes
``M x'' + B x' + K x = f_e`` through the lag), the velocity loop
``T x'' + x' = u`` by ZOH, and, in contact, the environment ``f = K_e x``.
The loops are ``control.compliance_laws``' ``admittance_force_row_loop``,
``admittance_compliant_row_loop`` and ``impedance_row_loop``; this module
evaluates them for every row a scenario's controller can put in each mode
(the ``analyze`` report and the pre-run check of validation).

A row is stable when every sampled pole has ``|z| < 1``; a force row in free
space (``K_e = 0``) has the integrator ``x`` (nothing holds the position) at
``z = 1`` exactly, which is not counted: the virtual dynamics must still be
stable.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from hybrid_systems.control.compliance_laws import (admittance_compliant_row_loop,
                                                    admittance_force_row_loop,
                                                    impedance_row_loop, least_damping_ratio)
from hybrid_systems.control.defaults import default_position_gain_per_s

__all__ = ["RowStability", "row_stability", "controller_rows", "scenario_rows",
           "COMPLIANT_ROWS_OUTSIDE_FORCE"]

#: Per controller kind (resolve.controller_variant) with virtual dynamics sampled at
#: Ts: the rows that are compliant outside force control. A new kind with its own
#: mass filter adds an entry (and its loop to _loop).
COMPLIANT_ROWS_OUTSIDE_FORCE = {
    "admittance": lambda ctl: list(ctl.selected_axes),
    "impedance": lambda ctl: list(ctl.task_directions),
}

#: Tolerance of the free-space integrator pole at z = 1.
_INTEGRATOR_TOL = 1e-9


@dataclass(frozen=True)
class RowStability:
    """One row of one law in one mode, sampled at ``period_s``."""

    direction: str
    mode: str                       # "force" or "compliant"
    env_stiffness: float            # K_e (N/m or N m/rad; 0: free space)
    time_constant_s: float
    spectral_radius: float          # largest |z| (the free-space integrator excluded)
    least_damping_ratio: float
    stable: bool

    def to_dict(self):
        return dict(self.__dict__)


def _loop(kind, mode, *, mass, damping, stiffness, env_stiffness, time_constant_s,
          position_gain_per_s, period_s):
    if kind == "admittance":
        if mode == "force":
            return admittance_force_row_loop(
                mass_kg=mass, damping_N_s_per_m=damping, env_stiffness_N_per_m=env_stiffness,
                time_constant_s=time_constant_s, period_s=period_s)
        return admittance_compliant_row_loop(
            mass_kg=mass, damping_N_s_per_m=damping, stiffness_N_per_m=stiffness,
            env_stiffness_N_per_m=env_stiffness, time_constant_s=time_constant_s,
            position_gain_per_s=position_gain_per_s, period_s=period_s)
    return impedance_row_loop(
        mass_kg=mass, damping_N_s_per_m=damping,
        stiffness_N_per_m=0.0 if mode == "force" else stiffness,
        env_stiffness_N_per_m=env_stiffness, time_constant_s=time_constant_s, period_s=period_s)


def row_stability(kind, mode, direction, *, mass, damping, stiffness, env_stiffness,
                  time_constant_s, position_gain_per_s, period_s):
    """RowStability of one row ("admittance" / "impedance", mode "force" / "compliant")."""
    with np.errstate(over="ignore", invalid="ignore"):
        _, Phi = _loop(kind, mode, mass=mass, damping=damping, stiffness=stiffness,
                       env_stiffness=env_stiffness, time_constant_s=time_constant_s,
                       position_gain_per_s=position_gain_per_s, period_s=period_s)
        poles = np.linalg.eigvals(Phi) if np.all(np.isfinite(Phi)) else np.array([np.inf])
    if mode == "force" and env_stiffness == 0.0:
        poles = poles[np.abs(poles - 1.0) > _INTEGRATOR_TOL]
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    ratio = least_damping_ratio(poles, period_s) if np.all(np.isfinite(poles)) else -1.0
    return RowStability(direction=direction, mode=mode, env_stiffness=float(env_stiffness),
                        time_constant_s=float(time_constant_s), spectral_radius=radius,
                        least_damping_ratio=float(ratio), stable=bool(radius < 1.0))


def controller_rows(kind, controller, *, force_directions, compliant_directions,
                    time_constants_s, position_gain_per_s, env_stiffness=None):
    """RowStability of every (row, mode, K_e, T) the controller can meet.

    ``force_directions``: rows that go to force control (the contact switch's, or the
    task's z and compliant rows); ``compliant_directions``: rows with virtual
    dynamics outside force control (admittance: ``selected_axes``; impedance: every
    task row). Force rows are checked in free space and, when ``env_stiffness``
    (N/m, translational rows only) is known, against it; compliant rows in free
    space. One entry per distinct time constant of ``time_constants_s``
    (the decoupling is exact for equal ones; unequal ones are bracketed).
    ``position_gain_per_s``: K_P per joint (the admittance's compliant rows).
    Returns a list of (path of the mass field, RowStability).
    """
    rows = []
    gains = np.atleast_1d(np.asarray(position_gain_per_s, dtype=float))
    for T in sorted({float(v) for v in time_constants_s}):
        k = float(gains[0]) if gains.size else 0.0
        for direction in controller.task_directions:
            linear = direction in ("x", "y", "z")
            i = "xyz".index(direction) if linear else ("rx", "ry", "rz").index(direction)
            mass_field = "mass_kg" if linear else "inertia_kg_m2"
            values = dict(
                mass=float(getattr(controller, mass_field)[i]),
                damping=float((controller.damping_N_s_per_m if linear
                               else controller.damping_N_m_s_per_rad)[i]),
                stiffness=float((controller.stiffness_N_per_m if linear
                                 else controller.stiffness_N_m_per_rad)[i]),
                time_constant_s=T, position_gain_per_s=k, period_s=controller.period_s)
            cases = []
            if direction in force_directions:
                cases.append(("force", 0.0))
                if linear and env_stiffness is not None:
                    cases.append(("force", float(env_stiffness)))
            if direction in compliant_directions:
                cases.append(("compliant", 0.0))
            for mode, ke in cases:
                rows.append((f"controller.{mass_field}[{i}]",
                             row_stability(kind, mode, direction, env_stiffness=ke, **values)))
    return rows


def scenario_rows(scenario, *, variant, force_directions, time_constants_s=None,
                  position_gain_per_s=None, env_stiffness=None):
    """:func:`controller_rows` for a scenario's admittance / impedance controller.

    ``variant`` is the controller kind's (``resolve.controller_variant``, or the kind's
    own ``variant``) and ``force_directions`` the scenario's force rows
    (``force_rows.force_directions``: the contact switch's, or the task's z and
    compliant x / y); the task's other compliant directions are added here. K_P is
    the controller's or T_VR^-1 / 4. [] for a controller kind without virtual
    dynamics. Both are arguments (not looked up here) so this module stays pure
    NumPy and imports nothing that imports the part kinds, which call it."""
    if variant not in COMPLIANT_ROWS_OUTSIDE_FORCE:
        return []
    ctl = scenario.controller
    T = np.asarray(time_constants_s if time_constants_s is not None
                   else scenario.velocity_loop.time_constants_s, dtype=float)
    if position_gain_per_s is None:
        position_gain_per_s = (ctl.position_gain_per_s if getattr(ctl, "position_gain_per_s", None)
                               else default_position_gain_per_s(T))
    force = list(force_directions)
    if scenario.task is not None:
        force += [d for d in scenario.task.compliant_directions if d not in force]
    return controller_rows(variant, ctl, force_directions=force,
                           compliant_directions=COMPLIANT_ROWS_OUTSIDE_FORCE[variant](ctl),
                           time_constants_s=T, position_gain_per_s=position_gain_per_s,
                           env_stiffness=env_stiffness)
