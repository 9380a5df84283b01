"""Scenario loading and validation: dotted paths, every problem at once, overrides."""

import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_systems import config as cfg
from hybrid_systems.config import Scenario
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import dump_scenario, load_scenario
from hybrid_systems.scenario_file import list_scenarios

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def _write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_shipped_scenario_loads_and_validates():
    files = sorted(SCENARIOS.glob("*.yaml"))
    assert len(files) >= 8
    for path in files:
        for name, _ in list_scenarios(path):
            scenario, loaded_name, _ = load_scenario(path, name)
            assert loaded_name == name
            assert isinstance(scenario, Scenario)


def test_shipped_figure_scenarios_have_the_papers_parameters():
    for stem, damping in [("fig3_damping_40", 40.0), ("fig4_damping_5", 5.0)]:
        for suffix in ("", "_fmu"):
            s, _, _ = load_scenario(SCENARIOS / f"{stem}{suffix}.yaml")
            assert s.controller.damping_N_s_per_m[2] == damping
            assert s.controller.period_s == 0.04
            assert s.contact_switch.threshold_N == 0.3
            assert s.contact_switch.directions == ["z"]
            assert s.contact_switch.desired_force == [0.0]
            env = s.environment
            if suffix:
                assert isinstance(env, cfg.FmuEnvironment)
                assert {p.name: p.value for p in env.parameters}["spring_stiffness"] == 1000.0
            else:
                assert isinstance(env, cfg.GuidedSpring) and env.stiffness_N_per_m == 1000.0
    for suffix in ("", "_fmu"):
        s, _, _ = load_scenario(SCENARIOS / f"fig5_designed{suffix}.yaml")
        assert s.gain_design is not None and s.gain_design.damping_ratio == [1.0]


def test_defaults_scenario_equals_the_schema_defaults():
    s, _, _ = load_scenario(SCENARIOS / "test_scenarios.yaml", "Defaults")
    d = Scenario()
    assert isinstance(s.velocity_loop, cfg.IdealVelocityLoop)
    assert isinstance(s.controller, cfg.ModifiedHybridController)
    assert s.controller.period_s == d.controller.period_s == 0.04
    assert s.plant.time_step == 0.001
    assert s.plant.discrete_contact_approximation == "sap"


def test_resolved_dump_loads_again(tmp_path):
    s, name, _ = load_scenario(SCENARIOS / "test_scenarios.yaml", "OneOfEverything")
    path = _write(tmp_path, dump_scenario(s, name))
    again, _, _ = load_scenario(path, name)
    # pydrake's config classes compare by identity: compare the full dumps.
    assert dump_scenario(again, name) == dump_scenario(s, name)
    assert again.controller == s.controller and again.environment == s.environment


def test_scenario_text_overrides(tmp_path):
    s, _, _ = load_scenario(SCENARIOS / "fig3_damping_40.yaml", scenario_text=(
        "{duration_s: 0.25, controller: !ClassicalHybridController {damping_N_s_per_m: "
        "[1.0, 2.0, 3.0]}}"))
    assert s.duration_s == 0.25
    assert isinstance(s.controller, cfg.ClassicalHybridController)
    assert s.controller.damping_N_s_per_m == [1.0, 2.0, 3.0]


def test_all_problems_are_reported_at_once_with_dotted_paths(tmp_path):
    path = _write(tmp_path, """
bad:
  duration_s: -1.0
  controller: {damping_N_s_per_m: [40.0, 0.0, 40.0], period_s: 0.0415}
  environment: !GuidedSpring {stiffness_N_per_m: -5.0}
  contact_switch: {directions: [zz]}
""")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    text = str(info.value)
    for fragment in ["duration_s: must be > 0", "controller.damping_N_s_per_m[1]: must be > 0",
                     "controller.period_s: must be a whole multiple",
                     "environment.stiffness_N_per_m: must be > 0 (got -5.0)",
                     "contact_switch.directions[0]: unknown value 'zz'", str(path)]:
        assert fragment in text, (fragment, text)
    assert len(info.value.problems) == 5
    assert isinstance(info.value, ValueError)


BROKEN = [
    ("misspelled key", "s:\n  controller: {dampin_N_s_per_m: [1, 2, 3]}\n",
     "controller.dampin_N_s_per_m: unknown key 'dampin_N_s_per_m' (did you mean "
     "'damping_N_s_per_m'?)"),
    ("wrong type", "s:\n  controller: {period_s: fast}\n",
     "controller.period_s: expected a number, got 'fast'"),
    ("negative stiffness", "s:\n  environment: !GuidedSpring {stiffness_N_per_m: -1000}\n",
     "environment.stiffness_N_per_m: must be > 0 (got -1000.0)"),
    ("unknown tag", "s:\n  velocity_loop: !PIVelocityLoop {}\n",
     "velocity_loop: unknown tag !PIVelocityLoop (did you mean !PiVelocityLoop?); allowed: "
     "!IdealVelocityLoop, !PiVelocityLoop"),
    ("missing FMU file", "s:\n  environment: !FmuEnvironment {fmu_path: vendor/NoSuch.fmu}\n",
     "environment.fmu_path: FMU file not found: 'vendor/NoSuch.fmu'"),
    ("wrong length", "s:\n  velocity_loop: !IdealVelocityLoop {time_constants_s: [0.03]}\n",
     "velocity_loop.time_constants_s: must have 7 entries (got 1"),
    ("non-positive T_VR", "s:\n  velocity_loop: !IdealVelocityLoop {time_constants_s: "
     "[0.03, 0.03, 0.0, 0.03, 0.03, 0.03, 0.03]}\n",
     "velocity_loop.time_constants_s[2]: must be > 0 (got 0.0)"),
    ("not yaml", "s: [unclosed\n", "not valid YAML"),
]


@pytest.mark.parametrize("label,text,fragment", BROKEN, ids=[b[0] for b in BROKEN])
def test_cli_validate_reports_broken_scenarios(tmp_path, label, text, fragment):
    path = _write(tmp_path, text)
    proc = subprocess.run([sys.executable, "-m", "hybrid_systems.cli", "validate", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert fragment in proc.stderr, proc.stderr
    assert str(path) in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_validate_and_list_ok():
    proc = subprocess.run([sys.executable, "-m", "hybrid_systems.cli", "list",
                           str(SCENARIOS / "test_scenarios.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[0].startswith("Defaults")
    assert "OneOfEverything" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "hybrid_systems.cli", "validate",
                           str(SCENARIOS / "fig3_damping_40.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "valid" in proc.stdout


def test_choosing_among_several_scenarios_is_required(tmp_path):
    with pytest.raises(ScenarioError, match="choose one with --scenario"):
        load_scenario(SCENARIOS / "test_scenarios.yaml")
    with pytest.raises(ScenarioError, match="did you mean 'Defaults'"):
        load_scenario(SCENARIOS / "test_scenarios.yaml", "Default")
