"""Force metrics of real runs that do not reach f_d (issue 19, docs/experiment.md).

The Fig. 5 rig asked to PULL with f_d = +5 N: the guided spring can only push,
so every touch ends with the controller backing off, the contact switch falls
back to position control and the reference presses in again (6 contact
phases), and the run ends at 0 N in position control. The former settling
time (|f - force_ref_z_N| in band to the end, 2.924 s) counted the fallback as
settled; it is null now, with its reason. (Validation now refuses the pull
itself, tests/test_prerun_checks.py; the metric must be honest without that
check too, so this run bypasses it.)
"""

from pathlib import Path

import pytest

from hybrid_systems.metrics import NULL_REASONS
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_a_pull_against_the_guided_spring_reports_no_settling(tmp_path):
    scenario, name, folder = load_scenario(ROOT / "scenarios" / "fig5_designed.yaml")
    scenario.contact_switch.desired_force = [5.0]
    resolution = resolve_scenario(scenario, folder, validate=False)
    result = run_scenario(resolution, name=name, out_dir=tmp_path, scenario_dir=folder,
                          progress=False, plot=False, write_signals=False)
    m = result.metrics
    assert m["status"] == "ok"
    assert m["contact_onsets"] == 6
    assert abs(m["final_force_N"]) < 1e-3
    assert result.signals["mode"].iloc[-1] == 0.0           # ended in position control
    for key in ("force_settling_time_s", "force_settling_to_final_time_s"):
        assert m[key] is None
        assert m["null_reasons"][key] == NULL_REASONS["not_in_force_control"]
