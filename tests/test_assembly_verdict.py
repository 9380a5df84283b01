"""The assembly verdict on the real geometry, end to end (issue 19, docs/assembly.md 3).

Each case the issue reported as a false "success", run through ``run_scenario``:
a fixture moved from under the peg (30 mm), a target inside the entrance funnel
(chamfer 9 mm), and the shipped hydroelastic + tilt scenario that touched
nothing. The hand-made frames of tests/test_assembly_metrics.py check the rule
itself; these check that the runner hands it the fixture as built.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.runner import run_scenario
from hybrid_systems.errors import ScenarioError
from hybrid_systems.scenario import load_scenario
from hybrid_systems.validation import validate_scenario

ROOT = Path(__file__).resolve().parents[1]
PEG = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"


def _load(name):
    return load_scenario(PEG, name)[0]


def _run(scenario, tmp_path, *, validate=True):
    resolution = resolve_scenario(scenario, PEG.parent, validate=validate)
    return run_scenario(resolution, name="verdict", out_dir=tmp_path, scenario_dir=PEG.parent,
                        progress=False, plot=False)


def test_a_fixture_30_mm_away_is_a_miss_and_the_depth_is_from_the_real_hole(tmp_path):
    s = _load("assembly_admittance_offset_1mm")
    dx, tilt = 0.03, 0.01
    s.environment.lateral_offset_m = [dx, 0.0]
    s.environment.tilt_rad = [0.0, tilt]
    s.duration_s = 2.8          # the task thinks it is done at about 2.3 s
    result = _run(s, tmp_path)
    assert result.ok, result.metrics
    a = result.metrics["assembly"]
    assert a["task_phase"] == "done"            # the task's own (nominal) view
    assert a["success"] is False
    assert "missed the hole" in a["reason"] and "never touched" in a["reason"]
    assert a["peak_contact_force_N"] == 0.0
    assert a["final_lateral_error_m"] == pytest.approx(dx, abs=1e-3)
    # The tip in the real hole frame, by hand at t = 0: gap_m above the nominal
    # entrance on its axis, H = N * Translation(dx, 0, 0) * RotY(tilt).
    gap = s.environment.gap_m
    c, si = math.cos(tilt), math.sin(tilt)
    first = result.signals.iloc[0]
    assert first["hole_tip_x_m"] == pytest.approx(-dx * c - gap * si, abs=1e-9)
    assert first["hole_tip_y_m"] == pytest.approx(0.0, abs=1e-9)
    assert first["hole_tip_depth_m"] == pytest.approx(-(-dx * si + gap * c), abs=1e-9)
    assert first["insertion_depth_m"] == pytest.approx(-gap, abs=1e-9)


def test_a_target_inside_the_funnel_is_refused_before_the_run():
    s = _load("assembly_admittance_offset_1mm")
    s.environment.chamfer_width_m = 0.009      # funnel 9 mm high at 45 deg, target 6 mm
    problems = validate_scenario(s)
    assert {p.path for p in problems} == {"task.target_depth_m", "assembly_metrics.target_depth_m"}
    assert all("chamfer's height 9 mm" in p.message for p in problems)
    # And through the loader (what `validate` and `run` call): exit 2, not a run.
    with pytest.raises(ScenarioError, match="chamfer's height 9 mm"):
        load_scenario(PEG, "assembly_admittance_offset_1mm",
                      scenario_text="{environment: !PegInHole {chamfer_width_m: 0.009}}")


def test_a_peg_only_in_the_funnel_is_no_success(tmp_path):
    # The same scenario run anyway (validation bypassed): the tip reaches 6 mm below
    # the top face, inside the funnel, without touching anything.
    s = _load("assembly_admittance_offset_1mm")
    s.environment.chamfer_width_m = 0.009
    s.duration_s = 2.8
    result = _run(s, tmp_path, validate=False)
    a = result.metrics["assembly"]
    assert a["task_phase"] == "done"
    assert a["success"] is False
    assert "never entered the bore" in a["reason"] and "in the funnel" in a["reason"]
    assert 0.0059 < a["final_depth_m"] < 0.009


def test_the_shipped_hydroelastic_tilted_scenario_inserts_through_contact(tmp_path):
    s = _load("assembly_admittance_hydroelastic_tilted")
    s.duration_s = 3.0
    result = _run(s, tmp_path)
    assert result.ok, result.metrics
    a = result.metrics["assembly"]
    assert a["success"], a["reason"]
    assert a["contact_model"] == "hydroelastic"
    assert a["first_contact_time_s"] < a["depth_reached_time_s"]
    assert a["peak_contact_force_N"] > 1.0
    # One figure, one source: the summary's peak contact force is the block's.
    assert result.metrics["peak_contact_force_N"] == a["peak_contact_force_N"]


def test_the_former_tilted_scenario_touched_nothing_and_is_not_a_success(tmp_path):
    # As shipped before: centred, the 0.01 rad tilt fits the clearance and the peg
    # never touches the fixture.
    s = _load("assembly_admittance_hydroelastic_tilted")
    s.environment.lateral_offset_m = [0.0, 0.0]
    s.environment.gap_m = 0.005
    s.duration_s = 2.6
    result = _run(s, tmp_path)
    a = result.metrics["assembly"]
    assert a["task_phase"] == "done" and a["peak_contact_force_N"] == 0.0
    assert a["success"] is False and "never touched the fixture" in a["reason"]
    assert math.isfinite(a["depth_reached_time_s"])     # the geometry alone would pass
    assert np.all(result.signals["contact_force_z_N"].to_numpy() == 0.0)
