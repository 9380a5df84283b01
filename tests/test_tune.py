"""hybrid-sim tune: the box grid, the optimizer's constraint and the verification sweep."""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import tune as tuning
from hybrid_systems.errors import ConfigError
from hybrid_systems.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def box_model():
    scenario, name, folder = load_scenario(REPO / "scenarios" / "fig5_designed.yaml")
    box = tuning.TuneBox(stiffness_N_per_m=(250.0, 4000.0), stiffness_samples=3,
                         time_constant_factor=(0.5, 2.0), time_constant_samples=2,
                         duration_s=3.0)
    return tuning.BoxModel.build(scenario, name, folder, box)


def test_the_grid_holds_the_corners_and_bad_ranges_name_their_field():
    grid = tuning.TuneBox(stiffness_samples=3, time_constant_samples=2).grid()
    corners = {(250.0, 0.5), (4000.0, 0.5), (250.0, 2.0), (4000.0, 2.0)}
    assert corners <= {(round(k, 6), round(t[0], 6)) for k, t, _ in grid}
    with pytest.raises(ConfigError, match="box.stiffness_N_per_m"):
        tuning.TuneBox(stiffness_N_per_m=(4000.0, 250.0)).grid()


def test_the_box_keeps_the_controllers_knowledge_and_varies_the_truth(box_model):
    kp = box_model.nominal_position_gain_per_s
    for (k, factor, _), r in zip(box_model.samples, box_model.resolved):
        assert r.scenario.environment.stiffness_N_per_m == pytest.approx(k)
        assert np.allclose(r.scenario.velocity_loop.time_constants_s, 0.03 * np.asarray(factor))
        assert np.allclose(r.position_gain_per_s, kp)          # K_P from the estimate


def test_the_designed_gains_lift_off_at_4x_and_the_tuned_ones_do_not(box_model):
    designs = tuning.reference_designs(box_model)
    one_d = tuning.evaluate_design(box_model, designs["1-D sampled design"])
    assert one_d["not_one_contact_phase"] >= 1      # docs/robustness.md: lift-off at 4x
    result = tuning.tune(box_model, maxiter=3, popsize=4, seed=1)
    check = tuning.evaluate_design(box_model, result.damping_z, result.position_gain_factor,
                                   result.velocity_feedback_z)
    # The result's own summary is the model's at its gains (no stale memo).
    assert check["worst_settling_s"] == pytest.approx(result.predicted["worst_settling_s"])
    assert result.feasible == (check["not_one_contact_phase"] + check["health_failures"] == 0)
    assert result.feasible


def test_the_verification_sweep_covers_the_grid(box_model, tmp_path):
    from hybrid_systems.sweep import load_sweep, resolve_sweep
    from hybrid_systems.scenario import dump_scenario

    result = tuning.TuneResult(damping_z=200.0, position_gain_factor=1.0, velocity_feedback_z=0.1,
                               position_gain_per_s=list(box_model.nominal_position_gain_per_s),
                               predicted={}, feasible=True, evaluations=0, message="")
    scenario_file = tmp_path / "tuned.yaml"
    scenario_file.write_text(dump_scenario(tuning.tuned_scenario(box_model, result), "tuned"))
    sweep_file = tmp_path / "verify.yaml"
    sweep_file.write_text(tuning.verification_sweep_text(box_model, scenario_file, "tuned"))
    resolved = resolve_sweep(load_sweep(sweep_file))
    assert len(resolved.points) == len(box_model.samples)
    assert "damping_N_s_per_m: [40.0, 40.0, 200.0]" in resolved.points[0].resolved_text


def test_the_command_writes_its_report(tmp_path, capsys):
    import json

    from hybrid_systems.cli import main

    code = main(["tune", str(REPO / "scenarios" / "fig5_designed.yaml"), "--stiffness-samples",
                 "2", "--tvr-samples", "2", "--maxiter", "1", "--popsize", "2", "--verify",
                 "none", "--duration", "2.0", "--out", str(tmp_path)])
    assert code == 0
    text = capsys.readouterr().out
    assert "reduced hybrid model" in text and "tuned gains" in text
    # The predictions on the grid are the optimizer's own data; Drake is the test.
    assert "in-sample for the tuned gains" in text and "out-of-sample test" in text
    assert "+-0.05 ms" in text and "+8 mN" in text
    report = json.loads((tmp_path / "tune.json").read_text())
    assert report["box"]["timing_margin_s"] == pytest.approx(5e-5)
    assert report["box"]["force_margin_N"] == pytest.approx(0.008)
    assert set(report["predicted_comparison"]) == {"1-D sampled design",
                                                   "continuous design (paper)", "tuned"}
    assert report["box"]["stiffness_N_per_m"] == [250.0, 4000.0]


def test_the_decoupled_law_is_tuned_with_its_extra_feedback():
    scenario, name, folder = load_scenario(
        REPO / "scenarios" / "fig5_designed.yaml",
        scenario_text="{controller: !DecoupledHybridController {period_s: 0.04}}")
    box = tuning.TuneBox(stiffness_N_per_m=(250.0, 4000.0), stiffness_samples=3,
                         time_constant_factor=(0.5, 2.0), time_constant_samples=2,
                         duration_s=3.0)
    model = tuning.BoxModel.build(scenario, name, folder, box)
    assert model.variant == "decoupled"
    designs = tuning.reference_designs(model)
    one_d = tuning.evaluate_design(model, designs["1-D sampled design"])
    assert one_d["not_one_contact_phase"] >= 1       # its designed D lifts off at 4x too
    result = tuning.tune(model, maxiter=3, popsize=4, seed=1)
    assert result.feasible
    tuned = tuning.tuned_scenario(model, result)
    assert tuned.controller.velocity_feedback_linear[2] == pytest.approx(
        result.velocity_feedback_z)


def test_a_box_of_per_joint_ranges_samples_its_corners_and_inside():
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S

    base = np.asarray(UNEQUAL_T_VR_SPREAD_S)
    ranges = tuple((0.5 * t, 2.0 * t) for t in base)
    box = tuning.TuneBox(time_constant_ranges_s=ranges, time_constant_samples=4)
    factors = box.time_constant_factors(base)
    assert len(factors) == 6 and all(len(f) == 7 for f in factors)
    assert np.allclose(factors[0], 0.5) and np.allclose(factors[1], 2.0)     # the diagonal
    inside = np.array(factors[2:])
    assert np.all((inside > 0.5) & (inside < 2.0))
    assert np.std(inside, axis=1).min() > 0.05        # joints vary independently
    assert factors == box.time_constant_factors(base)  # seeded: the same grid every run
    corners = tuning.TuneBox(time_constant_ranges_s=ranges, time_constant_samples=0,
                             time_constant_corners="all").time_constant_factors(base)
    assert len(corners) == 2 ** 7
    with pytest.raises(ConfigError, match="box.time_constant_ranges_s"):
        box.time_constant_factors(base[:3])
    with pytest.raises(ConfigError, match=r"box.time_constant_ranges_s\[2\]"):
        tuning.TuneBox(time_constant_ranges_s=ranges[:2] + ((0.1, 0.01),) + ranges[3:]
                       ).time_constant_factors(base)


def test_an_unequal_base_is_verified_with_its_own_per_joint_vectors(tmp_path):
    """The verification sweep of a scenario with unequal T_VR and a per-joint box holds
    each sample's whole T_VR vector (it was refused by name before)."""
    from hybrid_systems.scenario import dump_scenario
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    spread = list(UNEQUAL_T_VR_SPREAD_S)
    scenario, name, folder = load_scenario(
        REPO / "scenarios" / "fig5_designed.yaml",
        scenario_text=f"{{velocity_loop: !IdealVelocityLoop {{time_constants_s: {spread}}}}}")
    box = tuning.TuneBox(stiffness_N_per_m=(250.0, 4000.0), stiffness_samples=2,
                         time_constant_ranges_s=tuple((0.5 * t, 2.0 * t) for t in spread),
                         time_constant_samples=1, duration_s=2.0)
    model = tuning.BoxModel.build(scenario, name, folder, box)
    assert len(model.samples) == 2 * 3
    for (_, factor, _), r in zip(model.samples, model.resolved):
        assert np.allclose(r.scenario.velocity_loop.time_constants_s,
                           np.asarray(spread) * np.asarray(factor))
    result = tuning.TuneResult(damping_z=200.0, position_gain_factor=1.0, velocity_feedback_z=0.0,
                               position_gain_per_s=list(model.nominal_position_gain_per_s),
                               predicted={}, feasible=True, evaluations=0, message="")
    scenario_file = tmp_path / "tuned.yaml"
    scenario_file.write_text(dump_scenario(tuning.tuned_scenario(model, result), "tuned"))
    sweep_file = tmp_path / "verify.yaml"
    sweep_file.write_text(tuning.verification_sweep_text(model, scenario_file, "tuned"))
    resolved = resolve_sweep(load_sweep(sweep_file))
    assert len(resolved.points) == len(model.samples)
    swept = set()
    for p in resolved.points:
        from pydrake.common.yaml import yaml_load_typed

        from hybrid_systems.config import Scenario
        s = yaml_load_typed(schema=Scenario, data=p.resolved_text,
                            child_name=resolved.scenario_name)
        swept.add((s.environment.stiffness_N_per_m,
                   tuple(np.round(s.velocity_loop.time_constants_s, 9))))
    expected = {(k, tuple(np.round(np.asarray(spread) * np.asarray(f), 9)))
                for k, f, _ in model.samples}
    assert swept == expected


def _compliant_box_model(kind, **box):
    scenario, name, folder = load_scenario(
        REPO / "scenarios" / "assembly_guided_spring_compliance.yaml",
        f"guided_spring_{kind}_designed")
    settings = dict(stiffness_N_per_m=(250.0, 4000.0), stiffness_samples=3,
                    time_constant_factor=(0.5, 2.0), time_constant_samples=2, duration_s=3.0)
    settings.update(box)
    return tuning.BoxModel.build(scenario, name, folder, tuning.TuneBox(**settings))


@pytest.mark.parametrize("kind, names", [
    ("admittance", ["damping_z", "position_gain_factor", "mass_z"]),
    ("impedance", ["damping_z", "mass_z"])])
def test_the_compliant_laws_are_tuned_in_b_and_m(kind, names):
    model = _compliant_box_model(kind)
    assert model.variant == kind and model.gain_names == names
    designs = tuning.reference_designs(model)
    # Their 1-D B design is the resolved one; it lifts off at 4x (as the hybrid laws').
    one_d = tuning.evaluate_design(model, designs["1-D sampled design"])
    assert one_d["not_one_contact_phase"] >= 1
    result = tuning.tune(model, maxiter=3, popsize=4, seed=1)
    check = tuning.evaluate_design(model, result.gains)
    assert check["worst_settling_s"] == pytest.approx(result.predicted["worst_settling_s"])
    assert result.feasible == (check["not_one_contact_phase"] + check["health_failures"] == 0)
    tuned = tuning.tuned_scenario(model, result)
    assert tuned.controller.damping_N_s_per_m[2] == pytest.approx(result.damping_z)
    assert tuned.controller.mass_kg[2] == pytest.approx(result.mass_z)
    assert tuned.gain_design is None


def test_the_posture_gain_is_tuned_where_the_scenario_has_one():
    scenario, name, folder = load_scenario(
        REPO / "scenarios" / "fig5_designed.yaml",
        scenario_text="{controller: {null_space: !PostureNullSpace {gain_per_s: 1.0}}}")
    box = tuning.TuneBox(stiffness_samples=2, time_constant_samples=2, duration_s=2.0)
    model = tuning.BoxModel.build(scenario, name, folder, box)
    assert model.gain_names[-1] == "null_space_gain_per_s"
    assert model.nominal_null_space_gain_per_s == 1.0
    tuned = tuning.tuned_scenario(model, dict(model.nominal_gains(), null_space_gain_per_s=0.3))
    assert tuned.controller.null_space.gain_per_s == pytest.approx(0.3)
    # The gain reaches the model: a different posture gain, a different prediction.
    a = tuning.evaluate_design(model, model.nominal_gains())["results"]
    b = tuning.evaluate_design(model, dict(model.nominal_gains(),
                                           null_space_gain_per_s=4.0))["results"]
    assert any(x["controlled_peak_force_N"] != y["controlled_peak_force_N"]
               for x, y in zip(a, b))


def test_the_pareto_front_is_non_dominated_and_ranges_are_the_models():
    model = _compliant_box_model("admittance")
    evaluated = [(model.nominal_gains() | {"damping_z": D}, model.predict({"damping_z": D}))
                 for D in (15.0, 60.0, 165.0, 600.0, 2000.0)]
    front = tuning.pareto_from_evaluations(model, evaluated)
    assert front
    for a, b in zip(front, front[1:]):
        assert a["range_factor"] > b["range_factor"]
        assert a["worst_settling_within_s"] > b["worst_settling_within_s"]
    # Each row's range is what the model says at its gains: one contact phase and no
    # health failure at every sample of every stiffness in it.
    for row in front:
        results = model.predict(row["gains"])
        inside = [r for (k, _, _), r in zip(model.samples, results)
                  if row["low_N_per_m"] <= k <= row["high_N_per_m"]]
        assert all(r["contact_onsets"] == 1 and not r["predicted_health_failure"]
                   for r in inside)


def test_the_command_prints_the_pareto_front_when_no_gain_covers_the_box(tmp_path, capsys):
    """A box no gain set of the search can cover (D_z searched only in 4-6 N s/m, the
    Fig. 4 regime that rings and lifts off at the stiff end, as the model predicts):
    the command says so and prints the front with its verdict."""
    import json

    from hybrid_systems.cli import main

    code = main(["tune", str(REPO / "scenarios" / "fig5_designed.yaml"), "--stiffness-samples",
                 "3", "--tvr-samples", "2", "--damping-range", "4", "6", "--maxiter", "1",
                 "--popsize", "3", "--verify", "none", "--duration", "2.0",
                 # Without the lift-off margin: with it no set in 4-6 N s/m holds even
                 # the softest stiffness (its plate micro-bounce), and the front is empty.
                 "--force-margin", "-1", "--out", str(tmp_path)])
    assert code == 0
    text = capsys.readouterr().out
    report = json.loads((tmp_path / "tune.json").read_text())
    assert not report["tuned"]["feasible"]
    assert "NO feasible gains found" in text and "Pareto front" in text
    assert report["pareto_front"]
    assert all(row["range_factor"] < 16.0 for row in report["pareto_front"])


def _contact(times_s, force_N):
    return {"time_s": np.asarray(times_s), "contact_force_z_N": np.asarray(force_N)}


@pytest.mark.parametrize("trough_N, gap_samples, metric, margin", [
    (0.0, 4, 1, 2),      # a 16 ms gap: one phase by the metric's 20 ms, two with the margin
    (0.0, 5, 2, 2),      # a 20 ms gap: two phases either way
    (0.052, 6, 1, 2),    # a trough 2 mN above the threshold: below it with the force margin
    (0.07, 6, 1, 1),     # 20 mN above: one phase either way
])
def test_the_lift_off_margin_counts_what_the_models_errors_could_hide(trough_N, gap_samples,
                                                                       metric, margin):
    from hybrid_systems.metrics import count_contact_onsets

    t = np.arange(60) * 0.004
    f = np.full(t.size, 1.0)
    f[:5] = 0.0                               # the approach
    f[20:20 + gap_samples] = trough_N         # the dip after the impact
    assert count_contact_onsets(f, 0.05, t, 0.02) == metric
    assert tuning.margin_contact_onsets(_contact(t, f), log_period_s=0.004) == margin
    assert tuning.margin_contact_onsets(_contact(t, f), log_period_s=0.004,
                                        force_margin_N=0.0) == (2 if gap_samples >= 4
                                                                and trough_N < 0.05 else 1)


def test_the_margin_flags_the_corner_where_drake_lifted_off_and_the_metric_did_not():
    # docs/figures/tune/fig5_model2: these gains lift off in Drake at 4000 N/m, T_VR
    # 0.5x (rebound 0.454), where the model's own count is one phase (0.451).
    scenario, name, folder = load_scenario(REPO / "scenarios" / "fig5_designed.yaml")
    box = tuning.TuneBox(stiffness_N_per_m=(4000.0, 4000.0), stiffness_samples=2,
                         time_constant_factor=(0.5, 0.5), time_constant_samples=2,
                         duration_s=3.0)
    model = tuning.BoxModel.build(scenario, name, folder, box)
    gains = {"damping_z": 117.5, "position_gain_factor": 0.941, "velocity_feedback_z": 0.596}
    [result] = model.predict(gains)[:1]
    assert result["contact_onsets"] == 1
    assert result["margin_contact_onsets"] == 2
    # docs/tune.md: it is the shorter separation, not the force half, that flags it.
    from hybrid_systems.analysis import reduced_model, reduced_point
    point = reduced_point.point_from_resolved(model.resolved[0], gains={
        "damping_z": 117.5, "position_gain_per_s": model.nominal_position_gain_per_s * 0.941,
        "velocity_feedback_z": 0.596})
    signals = reduced_model.simulate([point], keep_signals=True)[0]["signals"]
    assert tuning.margin_contact_onsets(signals, log_period_s=0.0) == 1
    assert tuning.margin_contact_onsets(signals, log_period_s=point.log_period_s,
                                        force_margin_N=0.0) == 2
    # (the grid repeats the one point: 2 x 2 samples)
    assert tuning.evaluate_design(model, gains)["not_one_contact_phase"] == len(model.samples)
    model.box.force_margin_N = None                # the metric's count only
    assert tuning.evaluate_design(model, gains)["not_one_contact_phase"] == 0


def test_the_margins_default_to_the_measured_error_bounds():
    # docs/tune.md, "The safety margin": studies/tune_margin_errors.py measured them.
    box = tuning.TuneBox()
    assert box.timing_margin_s == pytest.approx(5e-5)
    assert box.force_margin_N == pytest.approx(0.008) == tuning.LIFT_OFF_FORCE_MARGIN_N


def test_the_command_line_defaults_are_the_documented_budget_and_margins():
    from hybrid_systems.cli import _parser
    from hybrid_systems.commands.tune import _tune_margins

    args = _parser().parse_args(["tune", "x.yaml"])
    assert (args.maxiter, args.popsize) == (40, 15)     # docs/tune.md: the seed check
    assert _tune_margins(args) == {}                    # TuneBox's measured defaults
    args = _parser().parse_args(["tune", "x.yaml", "--force-margin", "-1",
                                 "--timing-margin", "0"])
    assert _tune_margins(args) == {"force_margin_N": None, "timing_margin_s": 0.0}
    with pytest.raises(ConfigError, match="--timing-margin"):
        _tune_margins(_parser().parse_args(["tune", "x.yaml", "--timing-margin", "-1"]))
