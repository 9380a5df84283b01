"""The analysis and design tools applied to a scenario (``hybrid-sim analyze``/``design``).

The scenario gives the posture (``initial_joint_positions_rad``), T_VR (the
velocity loop), K_P and D (the controller), S (``contact_switch.directions``)
and K_e (the environment); ``hybrid_systems.analysis`` does the maths.

The kinematics of a spatial arm (the YuMi or any ``!SerialArm``) are read
from its plant (``robots.robot_kinematics``, a cached
``analysis.plant_kinematics.PlantKinematics``), the mass matrix of (25) from
the same model; the hand-written YuMi kinematics of ``analysis.kinematics``
remain the independent cross-check in the tests (equal to 1e-12).

Beside the paper's analysis, ``analyze`` reports the whole sampled contact
loop at the initial posture (``analysis.full_loop``: every pole, the coupling
c, the slow coupled pole and the bound no D can beat) and the coupling map
over the same sampled postures; ``design`` prints the 1-D rule's design, the
full-loop design, and whether the 1-D rule's promise is what the full loop
delivers (docs/full_loop_design.md).
"""

import copy
from pathlib import Path

import numpy as np

from hybrid_systems import config as cfg
from hybrid_systems.analysis import reduced_model, reduced_point
from hybrid_systems.analysis.kinematics import planar_jacobian, select_rows
from hybrid_systems.analysis.compliant_rows import scenario_rows
from hybrid_systems.analysis.full_loop import (
    analyze_sampling, coupling_map, design_full_loop_damping, full_loop, one_d_promise,
    slow_pole_bound,
)
from hybrid_systems.analysis.report import analysis_report, analyze
from hybrid_systems.errors import ConfigError, ScenarioError
from hybrid_systems.parts import kind_of
from hybrid_systems.resolve import (
    controller_variant, position_gain_per_s, resolve_scenario, posture_search_damping,
)
from hybrid_systems.force_rows import force_directions
from hybrid_systems.robots import robot_kinematics, robot_mass_matrices
from hybrid_systems.scenario import dump_scenario
from hybrid_systems.validation import validate_gain_design
from hybrid_systems.arm import YUMI_HOME_Q
from hybrid_systems.serial_arm import PANDA_HOME_Q
from hybrid_systems.analysis.linearization import joint_grid_map, selection_vector

__all__ = ["scenario_gains", "scenario_kinematics", "contact_loop_inputs", "analyze_scenario",
           "design_scenario", "map_joints"]

#: Joints swept by the stability map of ``analyze`` (YuMi: j2 and j4, the
#: shoulder and elbow pitch that shape the arm's posture the most; the same
#: indices are the Panda's shoulder and elbow pitch).
MAP_JOINTS_YUMI = (1, 3)


def map_joints(num_joints):
    """The two joints the stability map sweeps: (1, 3) with 4 joints or more, else (0, 1)."""
    return MAP_JOINTS_YUMI if num_joints >= 4 else (0, 1)


def scenario_kinematics(scenario):
    """The plant kinematics of the scenario's spatial arm (``robots.robot_kinematics``)."""
    return robot_kinematics(scenario.robot)


def _variant(controller):
    """The free-motion variant: the decoupled law's free motion is the modified one's
    (eq. 13, docs/decoupled_controller.md section 4); its contact loop keeps
    ``resolved.variant`` ("decoupled")."""
    return kind_of(controller).free_motion_variant


def scenario_gains(scenario, *, resolved=None):
    """(J at q0 with the task rows, T_VR, K_P, D of the task rows, q0) of a scenario.

    D is the resolved scenario's (``resolved.damping_per_direction``: the designed D
    when a gain design is on, else the controller's as written) when ``resolved``
    is given, else the controller's as written in ``scenario``."""
    q0 = np.asarray(scenario.initial_joint_positions_rad, float)
    ctl = scenario.controller
    T = np.asarray(scenario.velocity_loop.time_constants_s, float)
    # The run's K_P (written in by resolution; the same derivation when not yet).
    K = position_gain_per_s(scenario)
    # The report works in spatial order (analyze_scenario's ``task``): J's rows
    # and D in that order, whatever the order of controller.task_directions.
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    if not kind_of(scenario.robot).spatial:
        J = select_rows(planar_jacobian(q0, scenario.robot.link_lengths_m), task, ("x", "y"))
    else:
        J = select_rows(scenario_kinematics(scenario).tcp_jacobian(q0), task)
    damping_all = (resolved.damping_per_direction if resolved is not None else
                   dict(zip(cfg.DIRECTION_NAMES, list(ctl.damping_N_m_s_per_rad)
                            + list(ctl.damping_N_s_per_m))))
    D = np.array([damping_all[d] for d in task])
    return J, T, K, D, q0


def _robot_name(scenario):
    return kind_of(scenario.robot).report_name(scenario.robot)


def contact_loop_inputs(scenario, scenario_dir=None, *, resolved=None):
    """Everything the full contact loop needs, from the resolved scenario.

    Resolves ``scenario`` (the posture the run starts from, the designed D,
    the stiffness estimate) and returns a dict: ``resolved``, ``J`` (6, n) at
    q0, ``q0``, ``time_constants_s``, ``position_gain_per_s``,
    ``force_directions`` (spatial order), ``task_directions``, ``damping``
    and ``velocity_feedback`` of the force rows, ``stiffness_N_per_m`` (one
    per force row), ``variant``, ``period_s``; or None with ``reason`` when
    the scenario has no contact loop to analyze (no stiffness, no force
    direction). ``resolved``: the scenario's resolution when the caller has it
    (resolved once per command), else it is resolved here.
    """
    if resolved is None:
        resolved = resolve_scenario(scenario, scenario_dir)
    s = resolved.scenario
    ctl = s.controller
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    if resolved.variant not in FULL_LOOP_KINDS:
        return None, (f"the full-loop model is of the hybrid schemes {sorted(FULL_LOOP_KINDS)}; "
                      f"the {resolved.variant} rows decouple exactly (J J^+ = I, "
                      f"docs/compliance_controllers.md): see its per-row analysis")
    switched = force_directions(s)
    force = [d for d in cfg.DIRECTION_NAMES if d in switched]
    if not force or any(d not in task for d in force):
        return None, "no force-controlled direction among the task directions"
    if resolved.stiffness_estimate_N_per_m is None:
        return None, f"no stiffness estimate ({resolved.stiffness_source})"
    order = [switched.index(d) for d in force]
    return {
        "resolved": resolved, "q0": resolved.q0,
        "J": scenario_kinematics(s).tcp_jacobian(resolved.q0),
        "time_constants_s": resolved.time_constants_assumed_s,
        "position_gain_per_s": resolved.position_gain_per_s,
        "force_directions": force, "task_directions": task,
        "damping": [resolved.damping_per_direction[d] for d in force],
        "velocity_feedback": [resolved.velocity_feedback_per_direction[d] for d in force],
        "stiffness_N_per_m": [resolved.stiffness_estimate_N_per_m[i] for i in order],
        "variant": resolved.variant, "period_s": ctl.period_s}, None


def _loop_kwargs(inputs):
    keys = ("time_constants_s", "force_directions", "task_directions", "stiffness_N_per_m",
            "position_gain_per_s", "velocity_feedback", "variant", "period_s")
    return {k: inputs[k] for k in keys}


def _equal(values):
    values = np.asarray(values, dtype=float)
    return bool(np.all(values == values[0]))


def _package_arms():
    """The two arms the package ships, as robot configs: (name, config, home posture)."""
    return [("YumiRightArm", cfg.YumiRightArm(), np.array(YUMI_HOME_Q, float)),
            ("SerialArm franka_panda.urdf", cfg.SerialArm(), np.array(PANDA_HOME_Q, float))]


def _same_arm(a, b):
    return type(a) is type(b) and kind_of(a).same_model(a, b)


def _contact_loop_report(scenario, postures, scenario_dir, *, samples=200, seed=0,
                         resolved=None):
    """The ``full_loop``, ``slow_pole_bound``, ``coupling_map`` and
    ``coupling_map_other_arms`` keys of ``analyze`` (and the maps to plot).

    The coupling map of the scenario's arm is taken over the stability
    analysis' postures; beside it, each other arm the package ships (YuMi,
    Panda) with the same gains, over the same sampling of its own limits
    around its home posture, so that both arms' maps are in one report."""
    inputs, reason = contact_loop_inputs(scenario, scenario_dir, resolved=resolved)
    if inputs is None:
        return {"full_loop": None, "full_loop_reason": reason, "slow_pole_bound": None,
                "coupling_map": None, "coupling_map_other_arms": {}}, None
    kw = _loop_kwargs(inputs)
    loop = full_loop(inputs["J"], damping=inputs["damping"], **kw)
    data = loop.to_dict()
    data.update(posture_rad=[float(v) for v in inputs["q0"]],
                damping=list(inputs["damping"]),
                stiffness_N_per_m=list(inputs["stiffness_N_per_m"]))
    resolved = inputs["resolved"]
    bound = None
    T, K = inputs["time_constants_s"], inputs["position_gain_per_s"]
    c = np.linalg.eigvals(np.atleast_2d(loop.coupling)).real.max()
    if _equal(T) and _equal(K) and inputs["variant"] == "modified" \
            and not np.any(inputs["velocity_feedback"]):
        bound = slow_pole_bound(c, position_gain_per_s=K[0], time_constant_s=T[0],
                                period_s=inputs["period_s"])
    # The same postures as the stability analysis, at the run's posture first.
    sample = np.vstack([inputs["q0"], postures[1:]])
    cm = coupling_map(scenario_kinematics(resolved.scenario).tcp_jacobian, sample,
                      arm=_robot_name(scenario), damping=inputs["damping"], **kw)
    maps, others = [cm], {}
    for name, robot, home in _package_arms():
        kin = robot_kinematics(robot)
        if _same_arm(robot, scenario.robot) or kin.num_joints != len(inputs["q0"]):
            continue
        other = coupling_map(kin.tcp_jacobian, analyze_sampling(kin, home, samples=samples,
                                                                seed=seed, margin_rad=0.3),
                             arm=name, damping=inputs["damping"], **kw)
        maps.append(other)
        others[name] = other.summary()
    return {"full_loop": data, "slow_pole_bound": bound, "coupling_map": cm.summary(),
            "coupling_map_other_arms": others}, maps


def analyze_scenario(scenario, *, out_dir=None, samples=200, seed=0, points=61,
                     scenario_dir=None, validate=True):
    """The ``analyze`` report of a scenario: dict with ``json``, ``text``, ``plots``
    (per controller kind: ANALYZE_BY_KIND). ``validate=False``: the caller has
    validated ``scenario`` (the CLI, at load), it is not validated again."""
    posture = None
    # Resolved once, as the run does: the full loop and the reduced model read it.
    resolved = resolve_scenario(scenario, scenario_dir, validate=validate)
    if scenario.initial_posture_optimization is not None:
        # Analyze the posture the run starts from.
        posture = dict(resolved.posture_optimization.to_dict(),
                       q_requested_rad=[float(v) for v in resolved.q0_requested],
                       damping_used=posture_search_damping(scenario))
        scenario = copy.deepcopy(scenario)
        scenario.initial_joint_positions_rad = list(resolved.scenario.initial_joint_positions_rad)
        scenario.initial_posture_optimization = None
    kind = controller_variant(scenario.controller)
    if kind not in ANALYZE_BY_KIND:
        raise ConfigError("`analyze` has no analysis for this controller kind",
                          field="controller", value=type(scenario.controller).__name__,
                          allowed=sorted(ANALYZE_BY_KIND))
    return ANALYZE_BY_KIND[kind](scenario, out_dir=out_dir, samples=samples, seed=seed,
                                 points=points, scenario_dir=scenario_dir, posture=posture,
                                 resolved=resolved)


def _analyze_hybrid(scenario, *, out_dir, samples, seed, points, scenario_dir, posture,
                    resolved):
    """The paper's analysis (eq. (8)/(13), the alpha bounds, the stability map) and the
    full contact loop, for the modified and the classical hybrid schemes."""
    # D from the resolution, as the full loop below and the run read it (the
    # designed D when a gain design is on; issue 18 item 3).
    J, T, K, D, q0 = scenario_gains(scenario, resolved=resolved)
    ctl = scenario.controller
    task = [d for d in cfg.DIRECTION_NAMES if d in ctl.task_directions]
    force = force_directions(scenario)
    kwargs = dict(J=J, force_directions=force, task_directions=task, position_gain_per_s=K,
                  time_constants_s=T, variant=_variant(ctl), period_s=ctl.period_s)
    plots = []
    if kind_of(scenario.robot).spatial:
        kin = scenario_kinematics(scenario)
        # q0, then uniform samples inside the limits less 0.3 rad (seed ``seed``).
        postures = analyze_sampling(kin, q0, samples=samples, seed=seed, margin_rad=0.3)
        Js = select_rows(kin.tcp_jacobian(postures), task)
        # Keep the non-singular set of eq. (24): drop near-singular samples.
        keep = np.linalg.svd(Js, compute_uv=False).min(axis=-1) >= 0.03
        report = analyze(**kwargs, damping=D,
                         mass_matrix=robot_mass_matrices(scenario.robot, postures[keep]),
                         sample_jacobians=Js[keep], sample_postures=postures[keep])
        report["alpha_2_sampled_postures"] = int(keep.sum())
        report["robot"] = _robot_name(scenario)
        report["joint_names"] = list(kin.joint_names)
        loop_report, coupling = _contact_loop_report(scenario, postures, scenario_dir,
                                                     samples=samples, seed=seed,
                                                     resolved=resolved)
        if posture is not None and loop_report["full_loop"] is not None:
            loop_report["full_loop"]["posture_optimization"] = posture
        report.update(loop_report)
        if out_dir is not None:
            # lazy: matplotlib (0.3-0.7 s) only when analyze draws its maps (design draws none)
            from hybrid_systems.analysis.plots import plot_coupling_map, plot_stability_maps
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            ja, jb = map_joints(kin.num_joints)
            ranges = [(kin.position_lower_rad[j], kin.position_upper_rad[j]) for j in (ja, jb)]
            grid = joint_grid_map(lambda q: select_rows(kin.tcp_jacobian(q), task), q0, (ja, jb),
                                  ranges, selection_vector(force, task), K, T, points=points)
            path = Path(out_dir) / "stability_map.png"
            plot_stability_maps(grid, path, joint_names=list(kin.joint_names))
            plots.append(str(path))
            if coupling is not None:
                path = Path(out_dir) / "coupling_map.png"
                plot_coupling_map(coupling, path, title="coupling c and the slow pole over sampled "
                                  "postures (both arms, the scenario's gains)")
                plots.append(str(path))
    else:
        report = analyze(**kwargs)
    report["plots"] = plots
    report["controller_kind"] = controller_variant(ctl)
    report["damping_source"] = damping_source(resolved)
    text = [analysis_report(report), f"D (alpha_2, full loop)       {report['damping_source']}",
            LINEAR_MODELS_NOTE]
    report["reduced_model"], lines = reduced_model_prediction(resolved)
    text.extend(lines)
    return {"json": report, "text": "\n".join(text), "plots": plots}


def damping_source(resolved) -> str:
    """Where the D every part of ``analyze`` uses comes from (its label)."""
    if resolved.design is not None:
        return "designed (gain_design, at resolution)"
    return "as written (controller.damping_N_s_per_m / damping_N_m_s_per_rad)"


#: How the linear predictions of ``design`` and ``analyze`` are labelled.
LINEAR_MODELS_NOTE = ("predictions above: linear models (1-D rule analysis.design, full sampled "
                      "loop analysis.full_loop, continuous analysis.linearization); nothing "
                      "fitted, checked out of sample against the robustness sweeps "
                      "(docs/robustness.md)")


#: How the reduced model's prediction is labelled: its form was fixed while
#: comparing it with the sweeps of ``reduced_model.DEVELOPED_ON_SWEEPS``.
_REDUCED_MODEL_PROVENANCE = (
    "nothing fitted; in-sample on the seven shipped robustness sweeps its contact and "
    "sample-timing fixes were found on, out of sample on the two sweeps defined after them "
    "(docs/reduced_model.md)")


def reduced_model_prediction(resolved):
    """(JSON, text lines) of the reduced hybrid model's prediction for a ResolvedScenario.

    A scenario the model does not cover gives its reason instead.
    """
    try:
        point = reduced_point.point_from_resolved(resolved)
    except ConfigError as exc:
        return ({"model": reduced_model.MODEL_NAME, "covered": False, "reason": str(exc)},
                [f"{reduced_model.MODEL_NAME}: not covered ({exc})"])
    result = reduced_model.simulate([point])[0]
    data = {"model": reduced_model.MODEL_NAME, "covered": True,
            "validation": _REDUCED_MODEL_PROVENANCE,
            **{k: result[k] for k in reduced_model.PREDICTED_COLUMNS},
            "health_failure": result["predicted_health_failure"]}

    def show(value, unit):
        return "never" if value is None else f"{value:.4g}{unit}"

    lines = [f"{reduced_model.MODEL_NAME} ({_REDUCED_MODEL_PROVENANCE}) predicts for this run:",
             f"  contact phases {data['contact_onsets']}, rebound "
             f"{show(data['force_rebound_fraction'], '')}, controlled peak "
             f"{show(data['controlled_peak_force_N'], ' N')}, force settling "
             f"{show(data['force_settling_time_s'], ' s')}, health failure "
             f"{'yes' if data['health_failure'] else 'no'}"]
    return data, lines


def _analyze_compliant(scenario, *, out_dir, samples, seed, points, scenario_dir, posture,
                       resolved):
    """The admittance / impedance rows, each its own sampled loop (J J^+ = I): every
    row the controller can put in force or compliant mode, in free space and against
    the environment's stiffness estimate (analysis.compliant_rows). The paper's
    eq. (8)/(13) describe the hybrid schemes' kinematic coupling, which these laws do
    not have with equal joint time constants."""
    s = resolved.scenario
    stiffness = (resolved.stiffness_estimate_N_per_m[0]
                 if resolved.stiffness_estimate_N_per_m else None)
    rows = scenario_rows(s, variant=resolved.variant, force_directions=force_directions(s),
                         time_constants_s=resolved.time_constants_assumed_s,
                         position_gain_per_s=resolved.position_gain_per_s,
                         env_stiffness=stiffness)
    kind = resolved.variant
    equal_T = _equal(resolved.time_constants_assumed_s)
    report = {
        "controller_kind": kind, "period_s": s.controller.period_s,
        "time_constants_s": [float(v) for v in resolved.time_constants_assumed_s],
        "rows_decouple": equal_T, "stiffness_N_per_m": stiffness,
        "stiffness_source": resolved.stiffness_source,
        "rows": [dict(row.to_dict(), field=path) for path, row in rows],
        "stable": all(row.stable for _, row in rows), "plots": [],
    }
    lines = [f"controller kind               {kind} (each task row its own sampled loop: "
             f"J J^+ = I{'' if equal_T else '; UNEQUAL time constants: the rows couple, bracketed by each T'})",
             f"period Ts                     {s.controller.period_s:g} s",
             f"environment stiffness         "
             + (f"{stiffness:g} N/m ({resolved.stiffness_source})" if stiffness is not None
                else f"none ({resolved.stiffness_source}): free space only"),
             "row  mode       K_e (N/m)   T_VR (s)  max |z|   least damping ratio  stable"]
    for _, row in rows:
        lines.append(f"{row.direction:<4} {row.mode:<10} {row.env_stiffness:<11.4g} "
                     f"{row.time_constant_s:<9.4g} {row.spectral_radius:<9.5f} "
                     f"{row.least_damping_ratio:<20.4f} {row.stable}")
    lines.append(f"all rows stable               {report['stable']}")
    return {"json": report, "text": "\n".join(lines), "plots": []}


#: Per controller kind (resolve.controller_variant): the ``analyze`` report. A new
#: kind adds its entry (and one to DESIGN_LINES_BY_KIND).
ANALYZE_BY_KIND = {"modified": _analyze_hybrid, "classical": _analyze_hybrid,
                   "decoupled": _analyze_hybrid,
                   "admittance": _analyze_compliant, "impedance": _analyze_compliant}
#: The kinds the full contact-loop model (analysis.full_loop) describes.
FULL_LOOP_KINDS = frozenset({"modified", "classical", "decoupled"})


def design_scenario(scenario, *, name, out_dir, scenario_dir=None, validate=True):
    """The ``design`` report: designs D, writes a resolved scenario that uses it.

    ``validate=False``: the caller has validated ``scenario`` (the CLI, at load);
    only the gain design this adds when the scenario has none is checked here."""
    designed = copy.deepcopy(scenario)
    kind = controller_variant(designed.controller)
    if kind not in DESIGN_LINES_BY_KIND:
        raise ConfigError("`design` has no gain design for this controller kind",
                          field="controller", value=type(designed.controller).__name__,
                          allowed=sorted(DESIGN_LINES_BY_KIND))
    if designed.gain_design is None:
        # Damping ratio 1 for every force direction (one value stands for all).
        designed.gain_design = cfg.GainDesignConfig(damping_ratio=[1.0])
        if not validate:
            # The scenario was validated without it: its own rules (a stiffness to design
            # against, one value per force row), the only ones it adds.
            problems = validate_gain_design(designed, scenario_dir=scenario_dir)
            if problems:
                raise ScenarioError(filename=None, problems=problems)
    resolution = resolve_scenario(designed, scenario_dir, validate=validate)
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
    lines = DESIGN_LINES_BY_KIND[kind](data, force_directions(designed))
    if kind_of(designed.robot).spatial:
        full, text = _full_loop_designs(designed, scenario_dir, resolution)
        data.update(full)
        lines.extend(text)
    lines.append(LINEAR_MODELS_NOTE)
    data["reduced_model"], text = reduced_model_prediction(resolution)
    lines.extend(text)
    return {"json": data, "text": "\n".join(lines), "resolved_path": str(path)}


def _hybrid_design_lines(data, directions):
    lines = [f"designed D (N s/m) per force direction {list(data['force_directions'])}: "
             + ", ".join(f"{v:.6g}" for v in data["D_N_s_per_m"])]
    for key in ("continuous_poles", "discrete_poles"):
        if data.get(key):
            lines.append(f"{key}: " + ", ".join(
                f"{re:+.5g}{im:+.5g}j" for re, im in data[key]))
    return lines


def _compliant_design_lines(data, directions):
    """The compliant kinds' design report (``parts.controllers._compliant.CompliantDesign``):
    B per force row, each row's own 1-D rule."""
    return [f"designed B (N s/m) of the {data['law']} per force direction "
            f"{list(data['force_directions'])}: "
            + ", ".join(f"{v:.6g}" for v in data["B_N_s_per_m"]),
            f"  masses (kg) {', '.join(f'{v:g}' for v in data['mass_kg'])}; damping ratios "
            f"{', '.join(f'{v:g}' for v in data['damping_ratio'])}; stiffness (N/m) "
            f"{', '.join(f'{v:g}' for v in data['stiffness_N_per_m'])}; T_VR "
            f"{data['time_constant_s']:g} s; "
            + (f"sampled at Ts = {data['period_s']:g} s" if data["period_s"] else "continuous")
            + " (docs/compliance_controllers.md 1.2 / 2.1)"]


#: Per controller kind (resolve.controller_variant): the text of ``design``'s result.
DESIGN_LINES_BY_KIND = {"modified": _hybrid_design_lines, "classical": _hybrid_design_lines,
                        "decoupled": _hybrid_design_lines,
                        "admittance": _compliant_design_lines,
                        "impedance": _compliant_design_lines}


def _full_loop_designs(scenario, scenario_dir, resolved):
    """The 1-D rule's promise against the full loop, and the full-loop design of D.

    Returns (JSON keys ``one_d_promise`` and ``full_loop_design``, text lines).
    The full-loop design targets the smallest damping ratio the 1-D design
    actually delivers on the full loop (so that it is the fastest D at the
    same damping), and ``full_loop_design_target`` the ratio the 1-D rule
    was asked for (often out of reach on a coupled loop: it says so).
    """
    inputs, reason = contact_loop_inputs(scenario, scenario_dir, resolved=resolved)
    if inputs is None:
        return {"one_d_promise": None, "full_loop_design": None}, [
            f"full-loop design: not run ({reason})"]
    gd = scenario.gain_design
    switched = force_directions(scenario)
    order = [switched.index(d) for d in inputs["force_directions"]]
    ratio = [gd.damping_ratio[i] for i in order]
    kw = _loop_kwargs(inputs)
    if gd.domain != "discrete":
        kw["period_s"] = None
    promise = one_d_promise(inputs["J"], damping_ratio=ratio, **kw)
    delivered = promise["delivered_min_damping_ratio"]
    designs = {
        "at_delivered_damping": design_full_loop_damping(
            inputs["J"], target_damping_ratio=delivered, **kw),
        "at_requested_damping": design_full_loop_damping(
            inputs["J"], target_damping_ratio=float(min(ratio)), **kw),
        "fastest": design_full_loop_damping(inputs["J"], target_damping_ratio=None, **kw)}
    loop = promise["loop"].to_dict()
    promise_json = {k: v for k, v in promise.items() if k not in ("loop", "promised_poles")}
    promise_json["promised_poles"] = [[float(np.real(v)), float(np.imag(v))]
                                      for v in np.atleast_1d(promise["promised_poles"])]
    promise_json["loop"] = loop
    lines = ["", "1-D rule against the full sampled loop at the contact posture:"
             if kw["period_s"] else "1-D rule against the full loop at the contact posture:",
             "  " + promise["summary"]]
    if not promise["promise_kept"]:
        lines.append(f"  WARNING: the 1-D rule promises {promise['promised_rate_per_s']:.4g} 1/s; "
                     f"the full loop delivers {promise['delivered_rate_per_s']:.4g} 1/s (slow "
                     f"coupled pole, c = {_c(loop['coupling']):.4f}) at damping ratio "
                     f"{delivered:.3f}")
    key = "discrete_poles" if loop.get("discrete_poles") else "continuous_poles"
    lines.append(f"  every pole of the full loop with the 1-D D ({'z' if 'disc' in key else '1/s'}): "
                 + ", ".join(f"{re:+.5f}{im:+.5f}j" for re, im in loop[key]))
    lines.append("full-loop design of D (one D on the force rows, whole loop):")
    for name, res in designs.items():
        what = {"at_delivered_damping": f"fastest at damping ratio >= {delivered:.3f} (what the "
                                        f"1-D D delivers)",
                "at_requested_damping": f"fastest at damping ratio >= {min(ratio):g} (asked "
                                        f"of the 1-D rule)",
                "fastest": "fastest whole-loop decay"}[name]
        lp = res.loop
        slow = lp.slow_pole_z if lp.discrete_poles is not None else lp.slow_pole
        lines.append(f"  {what}: D = {', '.join(f'{v:.5g}' for v in res.D_N_s_per_m)} N s/m, "
                     f"slowest rate {res.decay_rate_per_s:.4g} 1/s (slow pole {slow:.5f}), "
                     f"smallest damping ratio {res.min_damping_ratio:.3f}"
                     + ("" if res.target_met or res.target_damping_ratio is None
                        else f" [target not met: {res.note}]"))
    return {"one_d_promise": promise_json,
            "full_loop_design": {k: v.to_dict() for k, v in designs.items()}}, lines


def _c(coupling):
    return float(np.linalg.eigvals(np.atleast_2d(np.asarray(coupling, float))).real.max())
