"""The reduced hybrid model: its law matrices, switch shortcut, SAP contact step,
discretization convergence, and agreement with stored Drake runs."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hybrid_systems.analysis import reduced_model as rm
from hybrid_systems.analysis import reduced_point as rp
from hybrid_systems.control import laws

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sweep_points():
    """The 63 resolved points of robustness_discrete and their stored Drake runs."""
    from pydrake.common.yaml import yaml_load_typed

    from hybrid_systems.config import Scenario
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    resolved = resolve_sweep(load_sweep(REPO / "scenarios/sweeps/robustness.yaml",
                                        "robustness_discrete"))
    stored = pd.read_csv(REPO / "docs/figures/robustness/robustness_discrete/robustness.csv")

    def point(index):
        p = resolved.points[index]
        scenario = yaml_load_typed(schema=Scenario, data=p.resolved_text,
                                   child_name=resolved.scenario_name)
        return rp.point_from_resolved(resolve_scenario(scenario, resolved.scenario_dir,
                                                       validate=False))
    return point, stored


def _random_point(point, rng, variant):
    return dataclasses.replace(point, variant=variant,
                               velocity_feedback=np.r_[np.zeros(5), 0.3],
                               null_space_gain_per_s=0.7, feedforward=True,
                               jacobian=point.jacobian + 0.01 * rng.standard_normal((6, 7)))


@pytest.mark.parametrize("variant", ["modified", "classical", "decoupled"])
def test_the_law_matrices_reproduce_the_real_law_on_random_inputs(sweep_points, variant):
    point, _ = sweep_points
    rng = np.random.default_rng(0)
    p = _random_point(point(24), rng, variant)
    if variant == "decoupled":
        p = dataclasses.replace(p, force_pinv_damping=0.02, force_manipulability_threshold=0.02)
    for selection in (np.zeros(6), np.r_[np.zeros(5), 1.0]):
        G = rp.law_matrices(p, selection)
        for _ in range(5):
            x_e, f, f_d, ff = (rng.standard_normal(6) for _ in range(4))
            v, zeta = rng.standard_normal(7), rng.standard_normal(7)
            direct = rp._law(p, selection, x_e, f, f_d, v, zeta, ff)
            assert np.allclose(G @ np.concatenate([x_e, f, f_d, v, zeta, ff]), direct,
                               rtol=1e-10, atol=1e-12)
        # The law is linear, not just affine: zero in, zero out.
        assert np.allclose(rp._law(p, selection, *[np.zeros(s) for s in (6, 6, 6, 7, 7, 6)]), 0)


def test_the_deadband_applied_before_the_law_is_the_laws_own(sweep_points):
    point, _ = sweep_points
    p = point(24)
    selection = np.r_[np.zeros(5), 1.0]
    width = laws.deadband_per_direction(("rx", "ry", "rz", "x", "y", "z"), 0.3, 0.03)
    for f_z in (-2.0, -0.31, -0.2, 0.0, 0.25, 0.9):
        f = np.r_[np.zeros(5), f_z]
        kwargs = dict(jacobian=p.jacobian, pose_error=np.zeros(6), force_desired=np.zeros(6),
                      joint_velocity=np.zeros(7), selection=selection,
                      position_gain=p.position_gain_per_s, damping=p.damping)
        inside = laws.modified_velocity_command(force_measured=f, deadband=width, **kwargs)
        before = laws.modified_velocity_command(
            force_measured=np.r_[np.zeros(5), laws.apply_deadband(f_z, width[5])], **kwargs)
        assert np.allclose(inside, before, atol=1e-15)


def test_the_switch_shortcut_skips_only_identity_transitions():
    rng = np.random.default_rng(1)
    switched = np.r_[np.zeros(5), 1.0]
    threshold, release = np.r_[[np.inf] * 5, 0.3], np.r_[[0.0] * 5, 0.1]
    state = laws.SwitchState(np.zeros(6), np.full(6, np.nan), math.nan)
    skipped = 0
    for step in range(3000):
        force = abs(rng.normal(0.3, 0.3))
        t = 0.04 * step
        new = laws.contact_switch_transition(state, np.r_[np.zeros(5), force], t,
                                             switched=switched, threshold=threshold,
                                             release=release, return_after_s=0.2)
        may_change = rm._switch_may_change(np.array([state.force_mode[5]]),
                                           np.array([state.lost_since[5]]),
                                           np.array([force]), 0.3, 0.1)[0]
        if not may_change:
            skipped += 1
            assert np.array_equal(new.force_mode, state.force_mode)
            assert np.array_equal(new.lost_since, state.lost_since, equal_nan=True)
            assert new.switch_time == state.switch_time or (
                math.isnan(new.switch_time) and math.isnan(state.switch_time))
        state = new
    assert skipped > 500


def test_the_contact_step_solves_saps_implicit_law_and_holds_the_static_force(sweep_points):
    point, _ = sweep_points
    p = point(24)
    c = rm._plate_constants([p])
    h = p.plant_step_s
    # One step of an impact: gamma = k max(0, -(phi0 + (h + tau) v_n+)), v_n+ = v_t - vp+,
    # the tool 10 um into the plate at the step's start.
    y, vp = np.zeros(1), np.zeros(1)
    s_tool, v_tool = np.array([-p.gap_m - 1e-5]), np.array([-0.03])
    y1, vp1, gamma = rm._plate_step(y, vp, s_tool, v_tool, c, h)
    phi0 = s_tool + p.gap_m - y
    tau = p.contact_damping_N_s_per_m / p.contact_stiffness_N_per_m
    assert gamma[0] > 0
    # 10 um above the plate at the step's start, closing at 0.03 m/s: SAP's law alone
    # would push (phi0 + (h + tau) v_n < 0), but Drake's point contact has no pair
    # until the geometries penetrate, so the step has no force.
    above = np.array([-p.gap_m + 1e-5])
    assert above + p.gap_m + (h + tau) * v_tool < 0
    _, _, gamma_above = rm._plate_step(y, vp, above, v_tool, c, h)
    assert gamma_above[0] == 0.0
    assert gamma[0] == pytest.approx(p.contact_stiffness_N_per_m
                                     * -(phi0[0] + (h + tau) * (v_tool[0] - vp1[0])), rel=1e-12)
    # Away from the plate: no force, the plate rests on its end stop.
    _, _, gamma = rm._plate_step(y, vp, np.array([0.0]), np.array([0.0]), c, h)
    assert gamma[0] == 0.0
    # The tool held 2 mm into the rest surface: the force settles at the spring
    # in series with the contact, K_e k / (K_e + k) x 2 mm.
    y, vp = np.zeros(1), np.zeros(1)
    for _ in range(5000):
        y, vp, gamma = rm._plate_step(y, vp, np.array([-p.gap_m - 0.002]), np.zeros(1), c, h)
    k_series = 1.0 / (1.0 / p.stiffness_N_per_m + 1.0 / p.contact_stiffness_N_per_m)
    assert gamma[0] == pytest.approx(k_series * 0.002, rel=1e-6)


def test_the_interval_step_is_the_single_step_repeated(sweep_points):
    point, _ = sweep_points
    points = [point(i) for i in (3, 24, 62)]
    c = rm._plate_constants(points)
    rng = np.random.default_rng(2)
    gap = np.array([p.gap_m for p in points])
    # A tool that dips 1 mm into the plate and leaves again within the interval.
    s_start = -gap[:, None] + 1e-3 * np.sin(np.linspace(0, np.pi, 40))[None, :] * -1.0
    v_tool = rng.normal(0.0, 0.02, size=(3, 40))
    y, vp = np.zeros(3), np.zeros(3)
    y1, vp1, block = rm._plate_interval(y, vp, s_start, v_tool, c, 1e-3)
    for j in range(40):
        y, vp, g = rm._plate_step(y, vp, s_start[:, j], v_tool[:, j], c, 1e-3)
        assert np.allclose(block[:, j], g, rtol=1e-12, atol=1e-12)
    assert np.allclose(y1, y) and np.allclose(vp1, vp) and block.max() > 0


def test_halving_the_step_changes_no_outcome(sweep_points):
    """Discretization convergence: the plant step h (the model's contact substep, Drake's
    plant step) halved twice, on a point that bounces and one that does not."""
    point, _ = sweep_points
    results = {}
    for index in (24, 62):
        base = point(index)
        # The linear model from the start (no recorded approach, which is at h = 1 ms).
        base = dataclasses.replace(base, approach_dq=np.zeros((0, 7)), approach_v=np.zeros((0, 7)),
                                   approach_u=np.zeros((0, 7)))
        for h in (1e-3, 5e-4, 2.5e-4):
            results[index, h] = rm.simulate([dataclasses.replace(base, plant_step_s=h)])[0]
    for index in (24, 62):
        fine, finer = results[index, 5e-4], results[index, 2.5e-4]
        assert results[index, 1e-3]["contact_onsets"] == fine["contact_onsets"] == \
            finer["contact_onsets"]
        assert fine["force_settling_time_s"] == pytest.approx(finer["force_settling_time_s"],
                                                              abs=0.041)
        assert fine["controlled_peak_force_N"] == pytest.approx(
            finer["controlled_peak_force_N"], rel=0.02)
    assert results[24, 1e-3]["contact_onsets"] == 1 and results[62, 1e-3]["contact_onsets"] == 2


def test_it_predicts_the_stored_drake_runs_it_was_not_fitted_to(sweep_points):
    point, stored = sweep_points
    # Soft, nominal, stiff ringing, lift-off at 4x (docs/robustness.md).
    indices = [3, 24, 45, 55, 62]
    predicted = rm.predict([point(i) for i in indices])
    for i, p in zip(indices, predicted):
        run = stored.loc[stored["point"] == i].iloc[0]
        assert (p["contact_onsets"] > 1) == (run["contact_onsets"] > 1), i
        assert p["force_settling_time_s"] == pytest.approx(run["force_settling_time_s"],
                                                           rel=0.10), i
        assert p["controlled_peak_force_N"] == pytest.approx(run["controlled_peak_force_N"],
                                                             rel=0.10), i
        assert abs(p["force_rebound_fraction"] - run["force_rebound_fraction"]) < 0.03, i
        assert not p["predicted_health_failure"]


def test_unsupported_scenarios_are_refused_by_field():
    from hybrid_systems.config import Scenario, Wall
    from hybrid_systems.errors import ConfigError

    scenario = Scenario(environment=Wall())
    with pytest.raises(ConfigError, match="environment"):
        rp._check_supported(scenario)


@pytest.mark.parametrize("unequal", [False, True])
def test_it_predicts_the_decoupled_fig5_run_of_drake(tmp_path, unequal):
    """The decoupled law through the same model, against its own Drake run (equal
    T_VR and the assumed unequal spread): nothing of these runs went into the model."""
    import json

    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S

    text = "{controller: !DecoupledHybridController {period_s: 0.04}, duration_s: 1.5"
    if unequal:
        text += (", velocity_loop: !IdealVelocityLoop {time_constants_s: "
                 f"{list(UNEQUAL_T_VR_SPREAD_S)}}}")
    scenario, name, folder = load_scenario(REPO / "scenarios/fig5_designed.yaml",
                                           scenario_text=text + "}")
    predicted = rm.predict([rp.point_from_resolved(resolve_scenario(scenario, folder))])[0]
    run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder,
                 progress=False, plot=False)
    run = json.loads((tmp_path / "metrics.json").read_text())
    assert run["status"] == "ok"
    assert predicted["contact_onsets"] == run["contact_onsets"] == 1
    assert predicted["force_settling_time_s"] == pytest.approx(run["force_settling_time_s"],
                                                               rel=0.10)
    assert predicted["controlled_peak_force_N"] == pytest.approx(
        run["controlled_peak_force_N"], rel=0.10)


def _unequal_scenario(duration_s, log_period_s):
    """robustness_unequal's point 3: the unequal T_VR spread at 1.41x, K_e 250 N/m against an
    estimate of 1000 N/m, where Drake's impact is a plate micro-bounce (two contact phases)."""
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S

    spread = [math.sqrt(2.0) * t for t in UNEQUAL_T_VR_SPREAD_S]
    text = ("{gain_design: {damping_ratio: [1.0], domain: discrete, stiffness_estimate_N_per_m: "
            "[1000.0], time_constants_estimate_s: [0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.03]}, "
            f"environment: !GuidedSpring {{stiffness_N_per_m: 250.0}}, duration_s: {duration_s}, "
            f"logging: {{period_s: {log_period_s}}}, "
            f"velocity_loop: !IdealVelocityLoop {{time_constants_s: {spread}}}}}")
    return load_scenario(REPO / "scenarios/fig5_designed.yaml", scenario_text=text)


def test_the_controller_samples_the_plant_after_its_first_step():
    """Drake steps the plant at t_k before the controller samples it: the command at
    t_k is the law at q(t_k + h), not at q(t_k). The model's approach commands equal
    Drake's to the servo's tracking error; the law at q(t_k) misses them 20x further."""
    from pydrake.systems.analysis import Simulator

    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import build_station

    scenario, _, folder = _unequal_scenario(0.3, 0.004)
    resolved = resolve_scenario(scenario, folder)
    p = rp.point_from_resolved(resolved)
    station = build_station(resolved)
    simulator = Simulator(station.diagram)
    controller = station.systems["controller"]
    context = controller.GetMyContextFromRoot(simulator.get_mutable_context())
    simulator.Initialize()
    worst_model, worst_at_t_k = 0.0, 0.0
    for k in range(2, len(p.approach_u)):
        simulator.AdvanceTo(k * p.period_s)
        at_t_k = controller.compute_command(*controller._inputs(context))
        simulator.AdvanceTo(k * p.period_s + p.plant_step_s)
        drake = context.get_discrete_state(0).CopyToVector()
        scale = np.linalg.norm(drake)
        worst_model = max(worst_model, np.linalg.norm(p.approach_u[k] - drake) / scale)
        worst_at_t_k = max(worst_at_t_k, np.linalg.norm(at_t_k - drake) / scale)
    # The plant follows the lag's reference to its stiff servo's tracking error (1e-7 rad).
    assert worst_model < 1e-4
    assert worst_at_t_k > 20 * worst_model


def test_the_tcp_height_is_second_order_accurate():
    """z(q + dq) = z(q) + J_z dq + dq^T H dq / 2 + O(dq^3), H from rp._tcp_z_hessian."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.robots import robot_plant

    scenario, _, folder = _unequal_scenario(0.3, 0.004)
    q = np.asarray(resolve_scenario(scenario, folder).q0, dtype=float)
    plant, instance, context = robot_plant(scenario)
    frame = plant.GetFrameByName(scenario.controller.tcp_frame, instance)
    H = rp._tcp_z_hessian(plant, instance, context, frame, q)
    world = plant.world_frame()
    plant.SetPositions(context, instance, q)
    Jz = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3),
                                           world, world)[5]

    def z(qq):
        plant.SetPositions(context, instance, qq)
        return frame.CalcPoseInWorld(context).translation()[2]

    rng = np.random.default_rng(4)
    for _ in range(5):
        dq = 2e-3 * rng.standard_normal(q.size)
        exact = z(q + dq) - z(q)
        assert abs(exact - Jz @ dq - 0.5 * dq @ H @ dq) < 0.02 * abs(exact - Jz @ dq)
    assert np.allclose(H, H.T)


def test_the_impact_is_drakes_step_by_step(tmp_path):
    """The impact at 1 ms against a Drake run logged at 1 ms: the plate is struck in the
    step in which Drake strikes it, leaves the tool for the same steps and is struck
    again in the same step (the micro-bounce Drake counts as a second contact phase)."""
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import run_scenario

    scenario, name, folder = _unequal_scenario(0.42, 0.001)
    model = rm.simulate([rp.point_from_resolved(resolve_scenario(scenario, folder))],
                        keep_signals=True)[0]["signals"]
    run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder, progress=False,
                 plot=False)
    drake = pd.read_csv(tmp_path / "signals.csv")
    n = min(len(drake), len(model["time_s"]))
    f_drake = drake["contact_force_z_N"].to_numpy()[:n]
    f_model = model["contact_force_z_N"][:n]
    window = (drake["time_s"].to_numpy()[:n] > 0.25)
    assert np.array_equal(f_drake[window] < 0, f_model[window] < 0)
    assert np.max(np.abs(f_drake - f_model)[window]) < 0.05 * np.max(np.abs(f_drake))
    onsets = np.flatnonzero((f_drake[1:] < 0) & (f_drake[:-1] == 0))
    assert len(onsets) == 2
