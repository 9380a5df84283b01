"""`analyze` reads D from the resolved scenario in every part (issue 18, item 3).

The paper's analysis (alpha_2 of eq. (25), over the sampled postures) and the
full contact loop use the same D: the designed one when a gain design is on.
Checked two ways: against the resolution's own D, and against the same
scenario with the designed D written into the YAML and no gain design (the
analysis must then be the same, number for number).
"""

import copy
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems import config as cfg
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import load_scenario
from hybrid_systems.scenario_analysis import analyze_scenario, scenario_gains

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _fig5_designed():
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    return scenario, folder


def test_scenario_gains_reads_the_resolved_designed_damping():
    scenario, folder = _fig5_designed()
    resolved = resolve_scenario(scenario, folder)
    task = [d for d in cfg.DIRECTION_NAMES if d in scenario.controller.task_directions]
    *_, D_written, _ = scenario_gains(scenario)
    *_, D_resolved, _ = scenario_gains(scenario, resolved=resolved)
    z = task.index("z")
    # The YAML's D_z is 40 N s/m; the design's (docs/gain_design.md) is ~163 N s/m.
    assert D_written[z] == pytest.approx(40.0)
    assert D_resolved[z] == pytest.approx(resolved.design.D_N_s_per_m[0], rel=1e-12)
    assert D_resolved[z] > 120.0
    assert np.array_equal(np.delete(D_resolved, z), np.delete(D_written, z))


def test_analyze_with_a_gain_design_equals_analyze_of_the_designed_damping_as_written():
    scenario, folder = _fig5_designed()
    designed = analyze_scenario(copy.deepcopy(scenario), scenario_dir=folder, samples=20)["json"]
    written = copy.deepcopy(scenario)
    D_z = designed["full_loop"]["damping"][0]
    written.controller.damping_N_s_per_m = [40.0, 40.0, float(D_z)]
    written.gain_design = None
    as_written = analyze_scenario(written, scenario_dir=folder, samples=20)["json"]
    assert designed["damping_source"].startswith("designed")
    assert as_written["damping_source"].startswith("as written")
    for key in ("alpha_2", "alpha_2_selected", "alpha_2_worst_posture_rad", "alpha_1_range",
                "max_real_part"):
        assert designed[key] == as_written[key], key
    assert designed["full_loop"]["spectral_radius"] == as_written["full_loop"]["spectral_radius"]
