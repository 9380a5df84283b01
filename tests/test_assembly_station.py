"""Assembly in the schema, the station and the runner.

The PegInHole environment, the AssemblyTask, the admittance and impedance
controllers and the assembly metrics as scenario parts: validation with
dotted paths, the designed gains against the closed forms derived by hand
(docs/compliance_controllers.md), the penetration check on hand-made contact
pairs, and end-to-end runs through ``run_scenario`` compared with the
hand-wired rig of tests/test_assembly_task.py.
"""

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems.errors import ConfigError
from hybrid_systems.health import check_clearance_penetration
from hybrid_systems.force_rows import force_directions
from hybrid_systems.resolve import resolve_scenario, stiffness_estimate
from hybrid_systems.runner import run_scenario
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import load_scenario
from hybrid_systems.validation import validate_scenario
from hybrid_systems.station import MakeHybridStation, exported_port_names

ROOT = Path(__file__).resolve().parents[1]
PEG = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"
SPRING = ROOT / "scenarios" / "assembly_guided_spring_compliance.yaml"


def _load(name, path=PEG):
    return load_scenario(path, name)[0]


def _paths(problems):
    return {p.path for p in problems}


# --------------------------------------------------------------------------
# Schema and validation


def test_the_new_parts_are_chosen_by_tag_and_fields():
    s = _load("assembly_impedance_offset_1mm")
    assert isinstance(s.controller, cfg.ImpedanceController)
    assert isinstance(s.environment, cfg.PegInHole)
    assert isinstance(s.task, cfg.AssemblyTask) and s.task.entry_depth_m == 0.0025
    assert isinstance(s.assembly_metrics, cfg.AssemblyMetricsConfig)


def test_every_problem_of_an_assembly_scenario_at_once_with_dotted_paths():
    s = _load("assembly_admittance_offset_1mm")
    s.task.period_s = 0.008                          # != controller.period_s
    s.task.compliant_directions = ["x", "z"]         # z carries the insertion force
    s.task.target_depth_m = 0.002                    # below the entry depth 2.5 mm
    s.environment.chamfer_angle_deg = 95.0
    s.environment.contact_model = "hydroelastic"
    s.environment.hydroelastic_margin_m = 1e-4       # > clearance / 4 = 75 um
    s.environment.lateral_offset_m = [0.001]
    s.controller.mass_kg = [1.0, 0.0, 1.0]
    s.controller.selected_axes = ["w"]
    paths = _paths(validate_scenario(s))
    assert {"task.period_s", "task.compliant_directions[1]", "task.target_depth_m",
            "environment.chamfer_angle_deg", "environment.hydroelastic_margin_m",
            "environment.lateral_offset_m", "controller.mass_kg[1]",
            "controller.selected_axes[0]"} <= paths


def test_a_wrong_contact_model_names_the_allowed_ones():
    s = _load("assembly_admittance_offset_1mm")
    s.environment.contact_model = "hydro"
    (problem,) = [p for p in validate_scenario(s) if p.path == "environment.contact_model"]
    assert "'point'" in problem.message and "'hydroelastic'" in problem.message


def test_task_and_metrics_need_the_peg_in_hole():
    s = _load("fig5_designed", ROOT / "scenarios" / "fig5_designed.yaml")
    s.task = cfg.AssemblyTask(period_s=s.controller.period_s)
    assert "task" in _paths(validate_scenario(s))
    s.task = None
    s.assembly_metrics = cfg.AssemblyMetricsConfig()
    assert "assembly_metrics" in _paths(validate_scenario(s))


def test_the_fixture_layout_rules_are_validation_problems():
    s = _load("assembly_admittance_offset_1mm")
    s.environment.chamfer_width_m = 0.02           # wider than the 10 mm wall
    with pytest.raises(ScenarioError) as info:
        resolve_scenario(s, PEG.parent)
    assert any(p.path.startswith("environment.") for p in info.value.problems)


def test_gain_design_lengths_follow_the_task_force_rows():
    s = _load("assembly_admittance_designed_offset_1mm")
    assert force_directions(s) == ["x", "y", "z"]
    s.gain_design.damping_ratio = [0.3, 0.3]
    (problem,) = [p for p in validate_scenario(s) if p.path == "gain_design.damping_ratio"]
    assert "['x', 'y', 'z']" in problem.message and "(or 1 for all of them)" in problem.message
    # One ratio stands for all three rows.
    s.gain_design.damping_ratio = [0.3]
    assert "gain_design.damping_ratio" not in _paths(validate_scenario(s))


def test_compliant_design_refuses_unequal_time_constants():
    s = _load("assembly_admittance_designed_offset_1mm")
    s.velocity_loop.time_constants_s = [0.03] * 6 + [0.02]
    assert "velocity_loop.time_constants_s" in _paths(validate_scenario(s))


# --------------------------------------------------------------------------
# Resolution: stiffness and designed gains against hand derivations


def test_stiffness_of_the_peg_in_hole_point_and_hydroelastic():
    s = _load("assembly_admittance_offset_1mm")
    assert stiffness_estimate(s)[0] == 1e5
    s.environment.contact_model = "hydroelastic"
    # 2 E a: 2 * 5e6 Pa * 0.01 m = 1e5 N/m (the point contact's default by design).
    assert stiffness_estimate(s)[0] == pytest.approx(1e5, rel=1e-12)


def test_designed_admittance_b_continuous_small_mass_is_the_hybrid_rule():
    # M -> 0, continuous: B T s^2 + B s + K_e, critical at B = 4 delta^2 K_e T.
    s = _load("guided_spring_admittance_designed", SPRING)
    s.controller.mass_kg = [1e-4] * 3
    s.gain_design.domain = "continuous"
    r = resolve_scenario(s, SPRING.parent)
    k_e = 1000.0 * 1e5 / (1000.0 + 1e5)           # the spring in series with the contact
    assert r.stiffness_estimate_N_per_m == [pytest.approx(k_e)]
    assert r.scenario.controller.damping_N_s_per_m[2] == pytest.approx(4 * k_e * 0.03, rel=2e-3)
    # x and y keep their configured value (not force rows here).
    assert r.scenario.controller.damping_N_s_per_m[:2] == [165.2, 165.2]


def test_designed_impedance_b_continuous_is_two_delta_sqrt_m_k():
    # The law cancels the lag exactly: M x'' + B x' + K_e x = 0, B = 2 delta sqrt(M K_e).
    s = _load("guided_spring_impedance_designed", SPRING)
    s.gain_design.domain = "continuous"
    s.gain_design.damping_ratio = [0.7]
    r = resolve_scenario(s, SPRING.parent)
    k_e = r.stiffness_estimate_N_per_m[0]
    assert r.scenario.controller.damping_N_s_per_m[2] == pytest.approx(
        2 * 0.7 * math.sqrt(4.95 * k_e), rel=1e-9)
    assert r.design.to_dict()["law"] == "impedance" and r.variant == "impedance"


def test_designed_impedance_at_the_natural_mass_is_self_consistent():
    # M = T B: the impedance is the paper's force law with D = B; its sampled
    # design for 1e5 N/m at 4 ms, ratio 0.3, must give back B = M / T.
    s = load_scenario(ROOT / "scenarios" / "test_scenarios.yaml", "OneOfEverythingAssembly")[0]
    r = resolve_scenario(s, ROOT / "scenarios")
    assert r.design.B_N_s_per_m == [pytest.approx(43.75 / 0.03, rel=1e-3)] * 3


def test_designed_admittance_sampled_matches_the_law_module():
    from hybrid_systems.control.compliance_laws import design_admittance_damping
    s = _load("assembly_admittance_designed_offset_1mm")
    r = resolve_scenario(s, PEG.parent)
    B = design_admittance_damping(mass_kg=1.0, env_stiffness_N_per_m=1e5, time_constant_s=0.03,
                                  damping_ratio=0.3, period_s=0.004)
    assert r.scenario.controller.damping_N_s_per_m == [pytest.approx(B)] * 3
    assert B == pytest.approx(1460.4, abs=0.1)     # docs/compliance_controllers.md section 3
    assert s.controller.damping_N_s_per_m == [165.2] * 3   # the caller's scenario untouched


# --------------------------------------------------------------------------
# Penetration check


def test_peg_penetration_by_hand():
    from hybrid_systems.environments.peg_in_hole import peg_penetration_m
    peg, wall, bottom, other = "peg", "wall", "bottom", "x"
    pairs = [(peg, wall, 2e-5), (bottom, peg, 5e-5), (other, wall, 1.0)]
    np.testing.assert_array_equal(peg_penetration_m(pairs, peg, {wall}), [2e-5, 5e-5])
    np.testing.assert_array_equal(peg_penetration_m([], peg, {wall}), [0.0, 0.0])


def test_clearance_penetration_check_by_hand():
    t = np.array([0.0, 0.1, 0.2])
    ok = check_clearance_penetration(t, [0.0, 2e-5, np.nan], 7.5e-5)
    assert ok.passed and ok.value == 2e-5
    bad = check_clearance_penetration(t, [0.0, 8e-5, 1e-5], 7.5e-5)
    assert not bad.passed and "t = 0.100" in bad.detail
    assert check_clearance_penetration(t, [np.nan] * 3, 7.5e-5).passed


# --------------------------------------------------------------------------
# Station and runs


def test_station_with_a_task_has_the_sequencer_in_place_of_reference_and_switch():
    station = MakeHybridStation(_load("assembly_classical_offset_1mm"), scenario_dir=PEG.parent)
    _, outputs = exported_port_names(station.diagram)
    assert {"task.task_state", "task.selection", "task.X_WT_desired",
            "controller.velocity_command", "environment.F_contact_W"} <= set(outputs)
    assert "contact_switch.mode" not in outputs
    assert "task" in station.systems and "contact_switch" not in station.systems
    names = station.loggers["signals"][1]
    assert {"task_state", "peg_wall_penetration_m", "task_ref_z_m"} <= set(names)


def test_compliant_controller_with_the_contact_switch_builds():
    station = MakeHybridStation(_load("guided_spring_impedance_designed", SPRING),
                                scenario_dir=SPRING.parent)
    assert type(station.systems["controller"]).__name__ == "ImpedanceVelocityController"
    assert station.systems["contact_switch"] is not None


def test_run_scenario_inserts_like_the_hand_wired_rig(tmp_path):
    """The same cell two ways: the station from YAML and tests' hand-wired
    rig (rigs.run_assembly): the same insertion time and peak force."""
    s = _load("assembly_admittance_offset_1mm")
    s.duration_s = 3.2
    result = run_scenario(s, name="adm", out_dir=tmp_path, scenario_dir=PEG.parent,
                          progress=False)
    assert result.ok, result.metrics
    a = result.metrics["assembly"]
    assert a["success"] and a["task_phase"] == "done" and a["contact_model"] == "point"
    assert result.metrics["health"]["clearance_penetration"]["passed"]
    # The depth column starts gap_m above the nominal entrance (the peg tip is the TCP).
    assert result.signals["insertion_depth_m"].iloc[0] == pytest.approx(-0.004, abs=1e-9)
    assert result.signals["insertion_depth_m"].max() == pytest.approx(a["max_depth_m"])
    phases = result.signals["task_state"].to_numpy()
    assert np.all(np.diff(phases) >= 0) and 1 in phases and phases[-1] == 3

    import sys
    sys.path.insert(0, str(Path(__file__).parent))
    from rigs import run_assembly
    from hybrid_systems.assembly_metrics import assembly_metrics, bore_geometry
    frame, _ = run_assembly(s.environment, s.controller, s.task, duration_s=3.2)
    hand = assembly_metrics(frame, s.assembly_metrics, bore=bore_geometry(s.environment))
    assert a["insertion_time_s"] == pytest.approx(hand["insertion_time_s"], abs=0.0081)
    assert a["peak_contact_force_N"] == pytest.approx(hand["peak_contact_force_N"], rel=0.02)


def test_a_missed_hole_is_a_result_not_an_error(tmp_path):
    s = _load("assembly_admittance_offset_1mm")
    s.environment.lateral_offset_m = [0.0, 0.0035]   # beyond the 2 mm funnel
    s.environment.gap_m = 0.002
    s.task.contact_timeout_s = 1.0
    s.duration_s = 2.2
    result = run_scenario(s, name="miss", out_dir=tmp_path, scenario_dir=PEG.parent,
                          progress=False)
    assert result.ok
    a = result.metrics["assembly"]
    assert a["success"] is False and "jammed" in a["reason"]
    assert a["task_jam_reason"] == "missed the hole"


def test_fig5_signals_keep_their_columns():
    station = MakeHybridStation(_load("fig5_designed", ROOT / "scenarios" / "fig5_designed.yaml"),
                                scenario_dir=ROOT / "scenarios")
    names = station.loggers["signals"][1]
    assert "task_state" not in names and "peg_wall_penetration_m" not in names
