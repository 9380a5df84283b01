"""Sweep files without simulations: parsing, designs, overrides, up-front validation."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from hybrid_systems.cli import main
from hybrid_systems.errors import ConfigError
from hybrid_systems.sweep import (SweepPointError, SweepSpecError, expand_factors, load_sweep,
                                  parse_path, parse_sweep, resolve_sweep)
from hybrid_systems.sweep.results import content_hash, flatten

REPO = Path(__file__).resolve().parents[1]
FIG5 = REPO / "scenarios" / "fig5_designed.yaml"
FIG5_FMU = REPO / "scenarios" / "fig5_designed_fmu.yaml"


def _spec(factors, base=FIG5, overrides=None, name="s"):
    node = {"base": {"file": str(base)}, "factors": factors}
    if overrides is not None:
        node["overrides"] = overrides
    return parse_sweep(name, node, filename=REPO / "scenarios" / "sweep_test.yaml")


def test_paths_parse_as_the_validator_prints_them():
    assert parse_path("controller.damping_N_s_per_m[2]") == ("controller", "damping_N_s_per_m", 2)
    assert parse_path("environment.parameters[6].value") == ("environment", "parameters", 6,
                                                             "value")
    for bad in ["", "a..b", "a[x]", "a.[1]", "1a", "a b"]:
        with pytest.raises(ValueError, match="dotted field path"):
            parse_path(bad)


def test_full_factorial_with_ranges_zip_and_pair():
    spec = _spec([
        {"path": "environment.stiffness_N_per_m", "log_range": {"start": 100, "stop": 10000,
                                                                "num": 3}},
        {"zip": [{"path": "duration_s", "values": [0.1, 0.2]},
                 {"path": "controller.period_s", "linear_range": {"start": 0.02, "stop": 0.04,
                                                                  "num": 2}}]},
        {"pair": {"paths": ["gain_design.stiffness_estimate_N_per_m", "reference.distance_m"],
                  "value": {"values": [2.0]}, "ratio": {"values": [0.5, 3.0]}}},
    ])
    rows = expand_factors(spec.factors)
    assert len(rows) == 3 * 2 * 2
    stiff = [a["environment.stiffness_N_per_m"] for a, _ in rows]
    assert stiff == [100.0] * 4 + [1000.0] * 4 + [10000.0] * 4  # first factor slowest
    first = rows[0][0]
    assert first["duration_s"] == 0.1 and first["controller.period_s"] == 0.02
    assert [a["reference.distance_m"] for a, _ in rows[:2]] == [1.0, 6.0]
    assert rows[1][1]["reference.distance_m / gain_design.stiffness_estimate_N_per_m"] == 3.0
    assert [a["controller.period_s"] for a, _ in rows[:4]] == [0.02, 0.02, 0.04, 0.04]


def test_random_designs_are_reproducible_and_latin_hypercube_stratifies():
    def design(method, seed, n=10):
        return _spec([{"random": {"method": method, "seed": seed, "samples": n, "axes": [
            {"path": "environment.stiffness_N_per_m", "log_uniform": {"low": 100, "high": 1e4}},
            {"path": "sensor.noise_std_N", "uniform": {"low": 0.0, "high": 1.0}},
            {"path": "environment.gap_m", "normal": {"mean": 0.005, "std": 0.001}}]}}])

    for method in ("latin_hypercube", "monte_carlo"):
        a = expand_factors(design(method, 3).factors)
        assert a == expand_factors(design(method, 3).factors)
        assert a != expand_factors(design(method, 4).factors)
        k = np.array([r["environment.stiffness_N_per_m"] for r, _ in a])
        assert np.all((k >= 100) & (k <= 1e4))
    lhs = expand_factors(design("latin_hypercube", 7).factors)
    u = sorted(r["sensor.noise_std_N"] for r, _ in lhs)
    # One sample in each tenth of [0, 1].
    assert [math.floor(x * 10) for x in u] == list(range(10))
    logk = sorted(math.log10(r["environment.stiffness_N_per_m"]) for r, _ in lhs)
    assert [math.floor((x - 2) * 5) for x in logk] == list(range(10))
    gaps = [r["environment.gap_m"] for r, _ in
            expand_factors(design("monte_carlo", 1, n=400).factors)]
    assert np.mean(gaps) == pytest.approx(0.005, abs=3e-4)
    assert np.std(gaps) == pytest.approx(0.001, rel=0.15)


@pytest.mark.parametrize("factors, where, message", [
    ([{"path": "duration_s", "values": []}], "factors[0].values", "non-empty list"),
    ([{"path": "duration_s", "log_range": {"start": 0, "stop": 1, "num": 3}}],
     "factors[0].log_range.start", "must be > 0"),
    ([{"path": "duration_s", "linear_range": {"start": 0, "stop": 1, "num": 0}}],
     "factors[0].linear_range.num", "integer >= 1"),
    ([{"path": "duration_s", "valuse": [1]}], "factors[0].valuse", "did you mean 'values'"),
    ([{"path": "duration_s", "values": [1], "log_range": {"start": 1, "stop": 2, "num": 2}}],
     "factors[0]", "exactly one of"),
    ([{"zip": [{"path": "a", "values": [1, 2]}, {"path": "b", "values": [1]}]}],
     "factors[0].zip", "same number of values"),
    ([{"path": "controller.damping_N_s_per_m", "values": [1]},
      {"path": "controller.damping_N_s_per_m[2]", "values": [2]}],
     "factors[1]", "varied twice"),
    ([{"random": {"method": "sobolx", "seed": 1, "samples": 2, "axes": [
        {"path": "duration_s", "uniform": {"low": 1, "high": 2}}]}}],
     "factors[0].random.method", "allowed: ['latin_hypercube', 'monte_carlo']"),
    ([{"random": {"seed": 1, "samples": 2, "axes": [
        {"path": "duration_s", "uniform": {"low": 2, "high": 1}}]}}],
     "factors[0].random.axes[0].uniform.high", "must be > low"),
    ([{"random": {"samples": 2, "axes": [
        {"path": "duration_s", "uniform": {"low": 1, "high": 2}}]}}],
     "factors[0].random.seed", "reproducible by its seed"),
])
def test_bad_sweep_specs_name_the_place(factors, where, message):
    with pytest.raises(SweepSpecError) as info:
        _spec(factors)
    assert isinstance(info.value, ConfigError)
    assert any(p == where and message in m for p, m in info.value.problems), info.value.problems


def test_unknown_field_paths_are_refused_with_the_valid_fields():
    spec = _spec([{"path": "environment.stifness_N_per_m", "values": [1.0]}])
    with pytest.raises(SweepSpecError) as info:
        resolve_sweep(spec)
    text = str(info.value)
    assert "factors[0]" in text and "did you mean 'stiffness_N_per_m'" in text
    assert "valid fields of GuidedSpring" in text
    spec = _spec([{"path": "controller.damping_N_s_per_m[3]", "values": [1.0]}])
    with pytest.raises(SweepSpecError, match=r"out of range: controller.damping_N_s_per_m has 3"):
        resolve_sweep(spec)


def test_a_field_inside_a_tagged_union_keeps_its_tag():
    # Untagged, Drake's loader would read the FMU environment as the union's
    # first alternative, a GuidedSpring.
    spec = _spec([{"path": "environment.gap_m", "values": [0.004]},
                  {"path": "environment.parameters[0].value", "values": [500.0]}], base=FIG5_FMU)
    point = resolve_sweep(spec).points[0]
    assert "!FmuEnvironment" in point.scenario_text
    resolved = yaml.safe_load(point.resolved_text.replace("!FmuEnvironment", ""))
    env = resolved["fig5_designed_fmu"]["environment"]
    assert env["gap_m"] == 0.004 and env["fmu_path"] == "fmus/GuidedSpring_fmi2.fmu"
    assert env["parameters"][0] == {"name": "spring_stiffness", "value": 500.0, "unit": "N/m"}
    assert len(env["parameters"]) == 6
    assert "!FmuEnvironment" in point.resolved_text


def test_scalars_fill_list_fields_and_indexes_replace_one_entry():
    spec = _spec([{"path": "velocity_loop.time_constants_s", "values": [0.05]},
                  {"path": "controller.damping_N_s_per_m[2]", "values": [99.0]},
                  {"path": "gain_design.stiffness_estimate_N_per_m", "values": [700.0]},
                  {"path": "initial_joint_velocities_rad_per_s", "values": [0.01, 0.02]}])
    points = resolve_sweep(spec).points
    body = yaml.safe_load(points[0].resolved_text)["fig5_designed"]
    assert body["velocity_loop"]["time_constants_s"] == [0.05] * 7
    assert body["controller"]["damping_N_s_per_m"] == [40.0, 40.0, 99.0]
    assert body["gain_design"]["stiffness_estimate_N_per_m"] == [700.0]
    # Null in the base scenario: as many entries as the validator asks for.
    assert body["initial_joint_velocities_rad_per_s"] == [0.01] * 7
    second = yaml.safe_load(points[1].resolved_text)["fig5_designed"]
    assert second["initial_joint_velocities_rad_per_s"] == [0.02] * 7


def test_bad_points_fail_the_whole_sweep_before_any_run():
    spec = _spec([{"path": "controller.damping_N_s_per_m[2]", "values": [40.0, -5.0, 60.0, 0.0]}],
                 overrides={"gain_design": None})
    with pytest.raises(SweepPointError) as info:
        resolve_sweep(spec)
    err = info.value
    assert isinstance(err, ConfigError)
    assert [(i, f) for i, f, _ in err.problems] == [(1, "controller.damping_N_s_per_m[2]"),
                                                    (3, "controller.damping_N_s_per_m[2]")]
    assert err.index == 1 and err.field == "controller.damping_N_s_per_m[2]"
    assert err.value == -5.0
    assert "point 1: controller.damping_N_s_per_m[2]: must be > 0 (got -5.0)" in str(err)
    assert "nothing was run" in str(err)


def test_cli_refuses_a_bad_sweep_with_exit_2(tmp_path, capsys):
    sweep = tmp_path / "bad.yaml"
    sweep.write_text(yaml.safe_dump({"bad": {
        "base": {"file": str(FIG5)}, "overrides": {"gain_design": None},
        "factors": [{"path": "environment.stiffness_N_per_m", "values": [1000.0, -1.0]}]}}))
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "point 1: environment.stiffness_N_per_m: must be > 0 (got -1.0)" in err
    assert not (out / "runs.jsonl").exists()
    # A dry run of a good sweep writes every point's overrides and runs nothing.
    sweep.write_text(yaml.safe_dump({"good": {
        "base": {"file": str(FIG5)},
        "factors": [{"path": "environment.stiffness_N_per_m", "values": [500.0, 2000.0]}]}}))
    assert main(["sweep", str(sweep), "--out", str(out), "--dry-run"]) == 0
    resolved = yaml.safe_load((out / "sweep_resolved.yaml").read_text())
    assert [p["values"] for p in resolved["points"]] == [
        {"environment.stiffness_N_per_m": 500.0}, {"environment.stiffness_N_per_m": 2000.0}]
    assert "!GuidedSpring {stiffness_N_per_m: 2000.0}" in resolved["points"][1]["scenario_text"]
    assert not (out / "runs.jsonl").exists()


def test_the_example_sweeps_resolve():
    path = REPO / "scenarios" / "sweeps" / "sweep_fig5.yaml"
    counts = {}
    for name in ("fig5_stiffness_damping", "fig5_stiffness_mismatch",
                 "fig5_velocity_loop_random", "fig5_tvr_mismatch"):
        counts[name] = len(resolve_sweep(load_sweep(path, name)).points)
    assert counts == {"fig5_stiffness_damping": 24, "fig5_stiffness_mismatch": 9,
                      "fig5_velocity_loop_random": 16, "fig5_tvr_mismatch": 5}
    # T_VR estimate vs truth: the estimate (null in the base) gets one entry per joint.
    last = resolve_sweep(load_sweep(path, "fig5_tvr_mismatch")).points[-1]
    body = yaml.safe_load(last.resolved_text)["fig5_designed"]
    assert body["gain_design"]["time_constants_estimate_s"] == [0.03] * 7
    assert body["velocity_loop"]["time_constants_s"] == [0.06] * 7
    with pytest.raises(SweepSpecError, match="holds 4 sweeps; choose one with --sweep"):
        load_sweep(path)


def test_content_hash_and_flatten():
    assert content_hash("a", "n", "v1") != content_hash("a", "n", "v2")
    assert content_hash("a", "n", "v1") == content_hash("a", "n", "v1")
    assert flatten({"health": {"energy": {"passed": True, "margin": 0.1}},
                    "D": [1.0, 2.0], "x": None}) == {
        "health.energy.passed": True, "health.energy.margin": 0.1, "D[0]": 1.0, "D[1]": 2.0,
        "x": None}


def test_results_table_flattens_health_and_metrics_in_a_stable_order():
    from hybrid_systems.sweep import SweepPoint, results_frame
    points = [SweepPoint(index=i, values={"environment.stiffness_N_per_m": k,
                                          "velocity_loop.time_constants_s": [0.03, 0.04]},
                         scenario_text="", resolved_text="", content_hash=f"h{i}")
              for i, k in enumerate([500.0, 1000.0, 2000.0])]
    ok = {"status": "ok", "metrics": {"status": "ok", "peak_force_N": 1.5, "contact_onsets": 1,
                                      "health": {"energy": {"passed": True, "margin": 0.2}},
                                      "designed_D_N_s_per_m": [163.4]},
          "point_wall_time_s": 1.0, "worker": "pid 1"}
    failed = {"status": "failed", "reason": "SimulationError: boom (at t = 0.2 s)",
              "metrics": {"status": "failed", "peak_force_N": 0.5, "contact_onsets": 0,
                          "health": {"energy": {"passed": False, "margin": -1.0}}},
              "point_wall_time_s": 0.5, "worker": "pid 2"}
    # Point 1 has no outcome (not run yet); the outcomes come in any order.
    frame = results_frame(points, {2: failed, 0: ok}, ("environment.stiffness_N_per_m",
                                                       "velocity_loop.time_constants_s"))
    assert list(frame.columns) == [
        "point", "status", "reason", "environment.stiffness_N_per_m",
        "velocity_loop.time_constants_s", "health.energy.passed", "health.energy.margin",
        "peak_force_N", "contact_onsets", "designed_D_N_s_per_m[0]", "point_wall_time_s",
        "point_cpu_time_s", "worker", "content_hash"]
    assert list(frame["point"]) == [0, 2]
    assert list(frame["health.energy.passed"]) == [True, False]
    assert frame["contact_onsets"].dtype == "int64"
    assert frame["velocity_loop.time_constants_s"][0] == "[0.03, 0.04]"
    assert pd.isna(frame["designed_D_N_s_per_m[0]"][1])
    assert frame["reason"][1].startswith("SimulationError")
