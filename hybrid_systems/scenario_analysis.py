"""The analysis and design tools applied to a scenario (``hybrid-sim analyze``/``design``).

The scenario gives the posture (``initial_joint_positions_rad``), T_VR (the
velocity loop), K_P and D (the controller), S (``contact_switch.directions``)
and K_e (the environment); ``hybrid_systems.analysis`` does the maths.
"""

import copy
from pathlib import Path

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.analysis.kinematics import planar_jacobian, select_rows, tcp_jacobian
from hybrid_systems.analysis.plots import plot_stability_maps
from hybrid_systems.analysis.report import analysis_report, analyze
from hybrid_systems.arm import YUMI_RIGHT_ARM_TABLE
from hybrid_systems.scenario import PlanarArm, dump_scenario

__all__ = ["scenario_gains", "analyze_scenario", "design_scenario"]

#: Joints swept by the stability map of ``analyze`` (YuMi: j2 and j3, the
#: shoulder and elbow pitch that shape the arm's posture the most).
MAP_JOINTS_YUMI = (1, 3)


def _variant(controller):
    return "classical" if isinstance(controller, cfg.ClassicalHybridController) else "modified"


def scenario_gains(scenario):
    """(J at q0 with the task rows, T_VR, K_P, D of the task rows, q0) of a scenario."""
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    ctl = scenario.controller
    T = np.asarray(scenario.velocity_loop.time_constants_s, float)
    K = (np.asarray(ctl.position_gain_per_s, float) if ctl.position_gain_per_s is not None
         else 0.25 / T)
    # The report works in spatial order (analyze_scenario's ``task``): J's rows
    # and D in that order, whatever the order of controller.task_directions.
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    if isinstance(scenario.robot, PlanarArm):
        J = select_rows(planar_jacobian(q0, scenario.robot.link_lengths_m), task, ("x", "y"))
    else:
        J = select_rows(tcp_jacobian(q0), task)
    damping_all = dict(zip(cfg.DIRECTION_NAMES, list(ctl.damping_N_m_s_per_rad)
                           + list(ctl.damping_N_s_per_m)))
    D = np.array([damping_all[d] for d in task])
    return J, T, K, D, q0


def analyze_scenario(scenario, *, out_dir=None, samples=200, seed=0, points=61):
    """The ``analyze`` report of a scenario: dict with ``json``, ``text``, ``plots``."""
    from hybrid_systems.analysis.linearization import joint_grid_map, selection_vector
    J, T, K, D, q0 = scenario_gains(scenario)
    ctl = scenario.controller
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    force = list(scenario.contact_switch.directions)
    kwargs = dict(J=J, force_directions=force, task_directions=task, position_gain_per_s=K,
                  time_constants_s=T, variant=_variant(ctl), period_s=ctl.period_s)
    plots = []
    if not isinstance(scenario.robot, PlanarArm):
        from hybrid_systems.analysis.bounds import yumi_mass_matrix
        rng = np.random.default_rng(seed)
        lo = np.array([r.lower_rad for r in YUMI_RIGHT_ARM_TABLE]) + 0.3
        hi = np.array([r.upper_rad for r in YUMI_RIGHT_ARM_TABLE]) - 0.3
        postures = np.vstack([q0, lo + (hi - lo) * rng.random((samples, 7))])
        Js = select_rows(tcp_jacobian(postures), task)
        # Keep the non-singular set of eq. (24): drop near-singular samples.
        keep = np.linalg.svd(Js, compute_uv=False).min(axis=-1) >= 0.03
        report = analyze(**kwargs, damping=D, mass_matrix=yumi_mass_matrix(postures[keep]),
                         sample_jacobians=Js[keep], sample_postures=postures[keep])
        report["alpha_2_sampled_postures"] = int(keep.sum())
        if out_dir is not None:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            ja, jb = MAP_JOINTS_YUMI
            ranges = [(YUMI_RIGHT_ARM_TABLE[j].lower_rad, YUMI_RIGHT_ARM_TABLE[j].upper_rad)
                      for j in (ja, jb)]
            grid = joint_grid_map(lambda q: select_rows(tcp_jacobian(q), task), q0, (ja, jb),
                                  ranges, selection_vector(force, task), K, T, points=points)
            path = Path(out_dir) / "stability_map.png"
            plot_stability_maps(grid, path, joint_names=[r.name for r in YUMI_RIGHT_ARM_TABLE])
            plots.append(str(path))
    else:
        report = analyze(**kwargs)
    report["plots"] = plots
    return {"json": report, "text": analysis_report(report), "plots": plots}


def design_scenario(scenario, *, name, out_dir, scenario_dir=None):
    """The ``design`` report: designs D, writes a resolved scenario that uses it."""
    from hybrid_systems.resolve import resolve_scenario
    designed = copy.deepcopy(scenario)
    if designed.gain_design is None:
        designed.gain_design = cfg.GainDesignConfig(
            damping_ratio=[1.0] * len(designed.contact_switch.directions))
    resolution = resolve_scenario(designed, scenario_dir)
    result = resolution.design
    designed = resolution.scenario
    data = result.to_dict()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    # The resolved scenario carries the designed D itself, not the request.
    resolved = copy.deepcopy(designed)
    resolved.gain_design = None
    path = out_dir / "scenario_resolved.yaml"
    path.write_text(f"# D designed by `hybrid-sim design` for damping ratio(s) "
                    f"{designed.gain_design.damping_ratio} ({designed.gain_design.domain} "
                    f"time)\n" + dump_scenario(resolved, name))
    data["resolved_scenario"] = str(path)
    lines = [f"designed D (N s/m) per force direction "
             f"{list(designed.contact_switch.directions)}: "
             + ", ".join(f"{v:.6g}" for v in data["D_N_s_per_m"])]
    for key in ("continuous_poles", "discrete_poles"):
        if data.get(key):
            lines.append(f"{key}: " + ", ".join(
                f"{re:+.5g}{im:+.5g}j" for re, im in data[key]))
    return {"json": data, "text": "\n".join(lines), "resolved_path": str(path)}
