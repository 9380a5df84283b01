"""--scenario_text overrides keep the base scenario's swappable classes unless tagged."""

from pathlib import Path

from hybrid_systems import config as cfg
from hybrid_systems.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_an_untagged_override_keeps_the_classical_controller():
    s, _, _ = load_scenario(SCENARIOS / "compare_classical_modified.yaml", "fig5_setup_classical",
                            scenario_text="{controller: {damping_N_s_per_m: [40, 40, 80]}}")
    assert isinstance(s.controller, cfg.ClassicalHybridController)
    assert s.controller.damping_N_s_per_m == [40.0, 40.0, 80.0]
    assert s.controller.period_s == 0.04  # the base's other fields stay


def test_an_untagged_override_keeps_an_fmu_environment_and_its_parameters():
    s, _, _ = load_scenario(SCENARIOS / "fig5_designed_fmu.yaml",
                            scenario_text="{environment: {gap_m: 0.004}}")
    assert isinstance(s.environment, cfg.FmuEnvironment)
    assert s.environment.gap_m == 0.004
    assert s.environment.parameters[0].name == "spring_stiffness"


def test_a_tag_still_switches_the_class():
    s, _, _ = load_scenario(SCENARIOS / "compare_classical_modified.yaml", "fig5_setup_classical",
                            scenario_text="{controller: !ModifiedHybridController {period_s: 0.02}}")
    assert isinstance(s.controller, cfg.ModifiedHybridController)
    assert s.controller.period_s == 0.02
