"""resolve_scenario: everything derived, once, on a copy; the station trusts it."""

import copy
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems import scenario as scenario_module
from hybrid_systems.analysis.design import design_force_damping
from hybrid_systems.analysis.kinematics import tcp_jacobian
from hybrid_systems.errors import ConfigError
from hybrid_systems.resolve import ResolvedScenario, resolve_scenario
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import dump_scenario, load_scenario
from hybrid_systems.station import MakeHybridStation

from rigs import edited_fmu_copy

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _fig5():
    return load_scenario(SCENARIOS / "fig5_designed.yaml")


def test_resolution_works_on_a_copy_and_fills_every_derived_value():
    scenario, _, folder = _fig5()
    before = dump_scenario(scenario, "x")
    resolved = resolve_scenario(scenario, folder)
    assert dump_scenario(scenario, "x") == before
    s = resolved.scenario
    T = np.asarray(s.velocity_loop.time_constants_s)
    # K_P = T_VR^-1 / 4 (the paper's section 4.2), exactly as the controller computed it.
    np.testing.assert_array_equal(resolved.position_gain_per_s, 0.25 / T)
    assert s.controller.position_gain_per_s == list(0.25 / T)
    assert resolved.variant == "modified" and resolved.num_joints == 7
    # The native guided spring: K_e = 1000 in series with the contact 1e5.
    assert resolved.stiffness_estimate_N_per_m == [pytest.approx(1000.0 * 1e5 / 101000.0)]
    assert resolved.damping_per_direction["z"] == s.controller.damping_N_s_per_m[2]
    assert resolved.damping_per_direction["rx"] == s.controller.damping_N_m_s_per_rad[0]


def test_designed_damping_equals_the_hand_written_kinematics_route():
    # Two routes to the same D: Drake's Jacobian of the robot's plant (the
    # resolver) and the hand-written YuMi kinematics (analysis.kinematics).
    scenario, _, folder = _fig5()
    resolved = resolve_scenario(scenario, folder)
    by_hand = design_force_damping(
        J=tcp_jacobian(resolved.q0), time_constants_s=scenario.velocity_loop.time_constants_s,
        stiffness_N_per_m=resolved.stiffness_estimate_N_per_m, damping_ratio=[1.0],
        velocity_feedback=[0.0], force_directions=["z"],
        task_directions=list(cfg.DIRECTION_NAMES), period_s=0.04)
    assert resolved.scenario.controller.damping_N_s_per_m[2] == pytest.approx(
        by_hand.D_N_s_per_m[0], rel=1e-12)
    assert resolved.design.D_N_s_per_m[0] == resolved.scenario.controller.damping_N_s_per_m[2]


def test_a_wrong_time_constant_estimate_moves_the_gains_not_the_plant():
    scenario, _, folder = _fig5()
    nominal = resolve_scenario(scenario, folder)
    wrong = copy.deepcopy(scenario)
    wrong.gain_design.time_constants_estimate_s = [0.06] * 7
    resolved = resolve_scenario(wrong, folder)
    np.testing.assert_allclose(resolved.position_gain_per_s, 0.25 / 0.06)
    assert resolved.scenario.velocity_loop.time_constants_s == [0.03] * 7
    # A slower assumed loop needs more damping (the sampled 1-D design,
    # docs/gain_design.md: D grows with T at a fixed Ts and K_e).
    assert (resolved.scenario.controller.damping_N_s_per_m[2]
            > nominal.scenario.controller.damping_N_s_per_m[2])


def test_the_station_does_not_validate_a_resolved_scenario_again(monkeypatch):
    scenario, _, folder = _fig5()
    resolved = resolve_scenario(scenario, folder)

    def refuse(*args, **kwargs):
        raise AssertionError("validated twice")

    monkeypatch.setattr(scenario_module, "validate_scenario", refuse)
    with MakeHybridStation(resolved) as station:
        assert station.resolved is resolved
        assert station.scenario.controller.damping_N_s_per_m[2] == pytest.approx(
            resolved.design.D_N_s_per_m[0])
    assert resolve_scenario(resolved) is resolved


def test_resolved_yaml_loads_back_to_the_same_scenario(tmp_path):
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed_fmu.yaml")
    resolved = resolve_scenario(scenario, folder)
    text = dump_scenario(resolved.scenario, "again")
    path = tmp_path / "resolved.yaml"
    path.write_text(text)
    again, _, again_folder = load_scenario(path)
    assert Path(again.environment.fmu_path).is_absolute()
    assert dump_scenario(resolve_scenario(again, again_folder).scenario, "again") == text


def _fmu_wall(**environment):
    scenario, _, folder = load_scenario(SCENARIOS / "test_scenarios.yaml", "OneOfEverythingFmu")
    scenario.gain_design = cfg.GainDesignConfig()
    # These tests are about the stiffness for the design, not the coupling
    # check (a 20000 N/m wall at 2 ms is refused by it: tests/test_health.py).
    scenario.environment.coupling_check = "warn"
    for key, value in environment.items():
        setattr(scenario.environment, key, value)
    return scenario, folder


def test_an_fmu_stiffness_parameter_of_its_own_name_drives_the_design():
    # The SpringDamperWall FMU calls its stiffness "stiffness" (no guessing of
    # names): at 20000 N/m the sampled design needs about 20x the D of 1000 N/m.
    scenario, folder = _fmu_wall(parameters=[cfg.FmuParameter("stiffness", 20000.0, "N/m")],
                                 stiffness_parameters=["stiffness"])
    resolved = resolve_scenario(scenario, folder)
    assert resolved.stiffness_estimate_N_per_m == [20000.0]
    assert resolved.scenario.controller.damping_N_s_per_m[2] == pytest.approx(3301.07, rel=1e-4)


def test_an_fmu_stiffness_not_set_in_the_mapping_comes_from_its_model_description():
    from fmpy import read_model_description
    scenario, folder = _fmu_wall(parameters=[], stiffness_parameters=["stiffness"])
    resolved = resolve_scenario(scenario, folder)
    description = read_model_description(str(resolved.fmu_path))
    start = next(float(v.start) for v in description.modelVariables if v.name == "stiffness")
    assert resolved.stiffness_estimate_N_per_m == [start]


def _vendor_copy(tmp_path, resolved_fmu):
    """Our wall FMU under another model name: to the project, a vendor's FMU."""
    return edited_fmu_copy(tmp_path / "VendorWall.fmu", resolved_fmu, lambda xml: xml.replace(
        'modelName="SpringDamperWall"', 'modelName="VendorWall"'))


def test_a_vendor_fmu_without_declared_stiffness_is_refused_for_a_design(tmp_path):
    scenario, folder = _fmu_wall()
    vendor = _vendor_copy(tmp_path, resolve_scenario(scenario, folder).fmu_path)
    scenario.environment.fmu_path = str(vendor)
    scenario.environment.stiffness_parameters = None
    with pytest.raises(ScenarioError, match="gain_design.stiffness_estimate_N_per_m: must be "
                                            "given: the FMU environment declares no stiffness"):
        resolve_scenario(scenario, folder)
    # Declared, it designs for the FMU's own value (no 1000 N/m assumed).
    scenario.environment.stiffness_parameters = ["stiffness"]
    scenario.environment.parameters = [cfg.FmuParameter("stiffness", 20000.0, "N/m")]
    assert resolve_scenario(scenario, folder).stiffness_estimate_N_per_m == [20000.0]


def test_an_unknown_fmu_stiffness_parameter_lists_the_real_ones():
    scenario, folder = _fmu_wall(parameters=[], stiffness_parameters=["spring_k"])
    with pytest.raises(ScenarioError, match=r"environment.stiffness_parameters.*'spring_k'"
                                            r"(.|\n)*'stiffness'"):
        resolve_scenario(scenario, folder)


def test_yaml_1_2_numbers_are_numbers(tmp_path):
    path = tmp_path / "numbers.yaml"
    path.write_text("s:\n  environment: !GuidedSpring {stiffness_N_per_m: 1e3, "
                    "contact_stiffness_N_per_m: 1.0e5}\n  duration_s: 2.5e-1\n")
    scenario, _, _ = load_scenario(path)
    assert scenario.environment.stiffness_N_per_m == 1000.0
    assert scenario.environment.contact_stiffness_N_per_m == 1e5
    assert scenario.duration_s == 0.25


def test_a_huge_scenario_file_is_refused_before_parsing(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text("s:\n  description: x\n" + "# padding\n" * 200_000)
    with pytest.raises(ScenarioError, match="at most 1024 KiB"):
        load_scenario(path)


def test_a_directory_is_not_a_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)
