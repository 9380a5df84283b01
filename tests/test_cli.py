"""The command line in a subprocess: smoke runs, failures, diagrams, replays."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
TEST_FILE = SCENARIOS / "test_scenarios.yaml"

REQUIRED_COLUMNS = (
    ["time_s"] + [f"q_{i}" for i in range(7)] + [f"qdot_{i}" for i in range(7)]
    + [f"qdot_cmd_{i}" for i in range(7)]
    + ["tcp_x_m", "tcp_y_m", "tcp_z_m", "tcp_ref_x_m", "tcp_ref_y_m", "tcp_ref_z_m",
       "force_x_N", "force_y_N", "force_z_N", "force_ref_z_N", "contact_force_z_N", "mode"])
REQUIRED_METRICS = ["status", "peak_force_N", "contact_onsets", "switch_time_s",
                    "force_settling_time_s", "max_position_deviation_m", "final_force_N",
                    "realtime_rate"]


def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "hybrid_systems.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


# The FMU, serial-arm and assembly runs through the command line are slow (each a
# fresh process that imports Drake and builds a larger station); their stations and
# runs are covered in-process by test_fmu_environment, test_serial_arm and
# test_assembly_station.
@pytest.mark.parametrize("name", ["Defaults", "OneOfEverything",
                                  pytest.param("OneOfEverythingFmu", marks=pytest.mark.slow),
                                  pytest.param("OneOfEverythingSerialArm",
                                               marks=pytest.mark.slow),
                                  pytest.param("OneOfEverythingAssembly",
                                               marks=pytest.mark.slow)])
def test_run_writes_every_result(tmp_path, name):
    out = tmp_path / name
    proc = _cli("run", TEST_FILE, "--scenario", name, "--scenario_text", "{duration_s: 0.4}",
                "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert f"results in {out}" in proc.stdout
    for file in ["signals.csv", "metrics.json", "scenario_resolved.yaml", "plot.png"]:
        assert (out / file).is_file(), file
    signals = pd.read_csv(out / "signals.csv")
    missing = [c for c in REQUIRED_COLUMNS if c not in signals]
    assert not missing
    assert signals.time_s.iloc[-1] == pytest.approx(0.4, abs=0.0041)
    metrics = json.loads((out / "metrics.json").read_text())
    assert [k for k in REQUIRED_METRICS if k not in metrics] == []
    assert metrics["status"] == "ok"
    # The resolved scenario loads again and validates.
    again = _cli("validate", out / "scenario_resolved.yaml", "--scenario", name)
    assert again.returncode == 0, again.stderr


def test_a_failing_run_keeps_what_it_simulated(tmp_path):
    from hybrid_systems.fmu_build import build_fmu
    # The fail_at_time hook is only in a test build (-DHS_TEST_HOOKS).
    hooked = build_fmu("GuidedSpring", 2, out_dir=tmp_path / "hooks", test_hooks=True)
    out = tmp_path / "failed"
    text = ("{duration_s: 1.0, environment: !FmuEnvironment {fmu_path: "
            f"'{hooked}', parameters: [{{name: fail_at_time, value: 0.3, "
            "unit: s}]}}")
    proc = _cli("run", TEST_FILE, "--scenario", "Defaults", "--scenario_text", text,
                "--out", out, "--no-progress")
    assert proc.returncode == 3, (proc.stdout, proc.stderr)
    assert "run stopped early" in proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed"
    assert "doStep" in metrics["reason"] or "fmi2DoStep" in metrics["reason"]
    assert metrics["simulated_time_s"] == pytest.approx(0.3, abs=0.002)
    signals = pd.read_csv(out / "signals.csv")
    # The last logged sample is within one logging period (4 ms) of the failure.
    assert 0.3 - 0.004 - 1e-9 <= signals.time_s.iloc[-1] <= 0.3
    assert len(signals) > 50
    assert (out / "scenario_resolved.yaml").is_file()


def test_bad_scenario_gives_a_short_message_and_no_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("bad:\n  controller: !ModifiedHybridController {damping_N_s_per_m: "
                   "[40, 40, -1]}\n")
    proc = _cli("run", bad, "--out", tmp_path / "x")
    assert proc.returncode == 2
    assert "controller.damping_N_s_per_m[2]: must be > 0 (got -1.0)" in proc.stderr
    assert "Traceback" not in proc.stderr
    debug = _cli("--debug", "run", bad, "--out", tmp_path / "x")
    assert debug.returncode == 2 and "Traceback" in debug.stderr
    missing = _cli("run", tmp_path / "nope.yaml")
    assert missing.returncode == 2 and "file not found" in missing.stderr


def _shipped_scenarios():
    from hybrid_systems.scenario_file import list_scenarios
    for path in sorted(SCENARIOS.glob("*.yaml")):
        for name, _ in list_scenarios(path):
            yield path, name


def test_shipped_diagrams_are_current():
    from hybrid_systems.diagrams import diagram_text
    from hybrid_systems.scenario import load_scenario
    stale = []
    for path, name in _shipped_scenarios():
        scenario, _, folder = load_scenario(path, name)
        dot = REPO / "diagrams" / f"{name}.dot"
        if not dot.is_file() or dot.read_text() != diagram_text(scenario, scenario_dir=folder):
            stale.append(name)
    assert not stale, (f"stale diagrams {stale}: regenerate with "
                       f"`hybrid-sim diagram scenarios/<file>.yaml --scenario <name>`")


def test_diagram_command_writes_dot_with_named_systems(tmp_path):
    proc = _cli("diagram", SCENARIOS / "fig5_designed.yaml", "--out-dir", tmp_path)
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "fig5_designed.dot").read_text()
    for system in ["controller", "contact_switch", "reference", "velocity_loop", "plant"]:
        assert f"name={system}" in text, system


def test_html_replay_is_written(tmp_path):
    out = tmp_path / "html"
    proc = _cli("run", TEST_FILE, "--scenario", "Defaults", "--scenario_text",
                "{duration_s: 0.1}", "--out", out, "--html", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    html = (out / "replay.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert len(html) > 10_000


def test_list_and_identify_and_design_json():
    proc = _cli("list", SCENARIOS / "fig3_damping_40.yaml")
    assert proc.returncode == 0 and proc.stdout.startswith("fig3_damping_40\t")
    proc = _cli("design", SCENARIOS / "fig5_designed.yaml", "--json", "--out",
                REPO / "results" / "_test_design")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert len(data["D_N_s_per_m"]) == 1 and data["D_N_s_per_m"][0] > 120
    assert data["discrete_poles"] and data["continuous_poles"]
    assert Path(data["resolved_scenario"]).is_file()
    proc = _cli("analyze", SCENARIOS / "fig5_designed.yaml", "--json", "--out",
                REPO / "results" / "_test_analysis")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ["variant", "eigenvalues", "max_real_part", "alpha_1_range", "alpha_2"]:
        assert key in data
    assert data["variant"] == "modified" and data["max_real_part"] < 0


@pytest.mark.slow  # two fresh processes with the Panda's full-loop design and maps
def test_analyze_and_design_of_a_serial_arm_print_the_full_loop(tmp_path):
    """The Panda through the command line: both designs, the broken promise, both arms' maps."""
    proc = _cli("design", SCENARIOS / "panda_fig5_designed.yaml", "--out", tmp_path / "d")
    assert proc.returncode == 0, proc.stderr
    assert "promise NOT kept" in proc.stdout and "WARNING: the 1-D rule promises 13.72" in proc.stdout
    assert "fastest at damping ratio >= 0.542" in proc.stdout
    proc = _cli("analyze", SCENARIOS / "panda_fig5_least_coupled.yaml", "--json",
                "--out", tmp_path / "a")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["full_loop"]["posture_optimization"]["coupling_best"] < 0.66
    assert data["joint_names"][6] == "panda_joint7"
    assert set(data["coupling_map_other_arms"]) == {"YumiRightArm"}
    assert (tmp_path / "a" / "coupling_map.png").is_file()


def test_identify_prints_the_fitted_time_constants():
    proc = _cli("identify", "--kind", "pi", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    text = json.dumps(data)
    assert "yumi_joint_1_r" in text and "yumi_joint_6_r" in text


def test_identify_per_joint_with_the_unequal_spread():
    """hybrid-sim identify --time-constants-s unequal: each joint's fitted T_VR,i is its own
    design value (chain order: joint 7 is the YuMi's third), bad input a clear error."""
    from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S
    proc = _cli("identify", "--kind", "pi", "--json", "--time-constants-s", "unequal")
    assert proc.returncode == 0, proc.stderr
    joints = json.loads(proc.stdout)["joints"]
    design = [j["design_time_constant_s"] for j in joints]
    assert design == pytest.approx(list(UNEQUAL_T_VR_SPREAD_S), rel=1e-12)
    for j in joints:
        assert abs(j["relative_deviation"]) < 0.05, j
    bad = _cli("identify", "--time-constants-s", "0.03,-1")
    assert bad.returncode != 0 and "--time-constants-s" in bad.stderr


def test_meshcat_binds_to_localhost(tmp_path):
    proc = _cli("run", TEST_FILE, "--scenario", "Defaults", "--scenario_text",
                "{duration_s: 0.05}", "--out", tmp_path / "m", "--meshcat", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    url = [line for line in proc.stdout.splitlines() if line.startswith("Meshcat: ")]
    assert url and url[0].startswith("Meshcat: http://localhost:"), proc.stdout
