"""Pre-run checks that name the cause (issue 19; docs/health.md "Before the run").

Each case ran before and failed later with a symptom (forces of 3e26 N and
Drake's "Hessian ... NaN", a run that exploded, a health failure without a
reason), or passed validation although it was wrong, or was refused for the
wrong field. Each is refused now with its dotted path and the cause.
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.compliant_rows import row_stability
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PEG = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"


def _problems(path, name, text):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, name, scenario_text=text)
    return {p.path: p.message for p in info.value.problems}


def test_impedance_mass_1e_6_is_refused_with_the_sampled_instability():
    problems = _problems(PEG, "assembly_impedance_offset_1mm",
                         "{controller: !ImpedanceController {mass_kg: [1.0e-6, 43.75, 43.75]}}")
    assert list(problems) == ["controller.mass_kg[0]"]
    message = problems["controller.mass_kg[0]"]
    assert "unstable at controller.period_s = 0.004 s" in message and "|z|" in message
    assert "natural mass T_VR B = 43.75" in message and "M > " in message and "2.73" in message


def test_the_row_check_by_hand():
    # Impedance row in free space, K = 0: v(k+1) = e v + (1 - e) u with
    # u = alpha v, alpha = 1 - T B / M: the velocity pole is e + (1 - e) alpha.
    T, Ts, B = 0.03, 0.004, 1458.3
    e = np.exp(-Ts / T)
    for M in (43.75, 1e-3):
        row = row_stability("impedance", "force", "z", mass=M, damping=B, stiffness=0.0,
                            env_stiffness=0.0, time_constant_s=T, position_gain_per_s=0.0,
                            period_s=Ts)
        expected = abs(e + (1.0 - e) * (1.0 - T * B / M))
        assert row.spectral_radius == pytest.approx(expected, rel=1e-9)
        assert row.stable == bool(expected < 1.0)
    # The bound of docs/compliance_controllers.md 2.3: M > T B (1 - e) / 2 = 2.73 kg here.
    bound = T * B * (1.0 - e) / 2.0
    assert bound == pytest.approx(2.73, abs=0.005)
    for M, stable in ((1.001 * bound, True), (0.999 * bound, False)):
        row = row_stability("impedance", "force", "z", mass=M, damping=B, stiffness=0.0,
                            env_stiffness=0.0, time_constant_s=T, position_gain_per_s=0.0,
                            period_s=Ts)
        assert row.stable is stable
    # The admittance's exact ZOH mass filter is stable for any M > 0 (a = exp(-B Ts / M)).
    row = row_stability("admittance", "force", "z", mass=1e-6, damping=B, stiffness=0.0,
                        env_stiffness=0.0, time_constant_s=T, position_gain_per_s=0.0,
                        period_s=Ts)
    assert row.stable


def test_a_posture_outside_a_joint_limit_names_the_joint():
    problems = _problems(ROOT / "scenarios" / "panda_fig5_designed.yaml", None,
                         "{robot: !SerialArm {home_q: [0.0, -0.3, 0.0, 0.1, 0.0, 1.9, 0.78]}}")
    assert "robot.home_q[3]" in problems
    assert "'panda_joint4'" in problems["robot.home_q[3]"]
    assert "[-3.0718, -0.0698]" in problems["robot.home_q[3]"]
    problems = _problems(ROOT / "scenarios" / "fig5_designed.yaml", None,
                         "{initial_joint_positions_rad: [0, 0, 0, 0, 0, 0, 9.0]}")
    assert list(problems) == ["initial_joint_positions_rad[6]"]


def test_a_force_beyond_the_guided_springs_travel_is_refused():
    problems = _problems(ROOT / "scenarios" / "fig5_designed.yaml", None,
                         "{contact_switch: {desired_force: [-40.0]}}")
    message = problems["contact_switch.desired_force[0]"]
    assert "1000 N/m x 0.03 m = 30 N" in message and "end stop" in message
    # 30 N is what it can give: valid.
    load_scenario(ROOT / "scenarios" / "fig5_designed.yaml",
                  scenario_text="{contact_switch: {desired_force: [-29.0]}}")


def test_a_pull_on_a_contact_is_refused():
    problems = _problems(ROOT / "scenarios" / "fig5_designed.yaml", None,
                         "{contact_switch: {desired_force: [5.0]}}")
    assert "can only push" in problems["contact_switch.desired_force[0]"]


def test_repeated_directions_are_refused():
    problems = _problems(PEG, "assembly_admittance_offset_1mm",
                         "{task: {compliant_directions: [x, x]}}")
    assert list(problems) == ["task.compliant_directions[1]"]
    problems = _problems(ROOT / "scenarios" / "fig5_designed.yaml", None,
                         "{contact_switch: {directions: [z, z], desired_force: [0.0, 0.0]}}")
    assert "contact_switch.directions[1]" in problems


def test_a_tiny_clearance_blames_the_clearance():
    problems = _problems(PEG, "assembly_admittance_offset_1mm",
                         "{environment: !PegInHole {clearance_m: 1.0e-6}}")
    assert list(problems) == ["environment.clearance_m"]
    assert "task.contact_threshold_N = 1 N" in problems["environment.clearance_m"]
    problems = _problems(PEG, "assembly_admittance_hydroelastic_tilted",
                         "{environment: !PegInHole {clearance_m: 1.0e-6}}")
    assert list(problems) == ["environment.clearance_m"]
    assert "hydroelastic_margin_m = 1e-05 m" in problems["environment.clearance_m"]
    # A margin moved from its default is the one named.
    problems = _problems(PEG, "assembly_admittance_hydroelastic_tilted",
                         "{environment: !PegInHole {hydroelastic_margin_m: 1.0e-4}}")
    assert list(problems) == ["environment.hydroelastic_margin_m"]
    assert "environment.clearance_m = 0.0003 m" in problems["environment.hydroelastic_margin_m"]
