"""Robustness maps: a sweep's outcomes joined with the design models' predictions."""

from pathlib import Path

import pandas as pd
import pytest

from hybrid_systems.robustness import agreement, write_robustness_report
from hybrid_systems.sweep import load_sweep, resolve_sweep, run_sweep

REPO = Path(__file__).resolve().parents[1]


def test_agreement_counts_bounces_and_leaves_failed_runs_out():
    table = pd.DataFrame({
        "point": [0, 1, 2, 3, 4],
        "status": ["ok", "ok", "ok", "ok", "failed"],
        "reason": [None, None, None, None, "HealthCheckFailed: velocity_tracking"],
        "contact_onsets": [1, 3, 2, 1, 0],
        "predicted_predicted_bounce": [False, True, False, True, True],
    })
    summary = agreement(table)
    # Points 0 and 1 agree; 2 bounced unpredicted; 3 predicted, did not bounce;
    # 4 failed and is no data point.
    assert summary["agreement_fraction"] == pytest.approx(0.5)
    assert summary["bounce_not_predicted"] == [2]
    assert summary["predicted_not_simulated"] == [3]
    assert summary["points_failed"] == 1 and summary["points_ran_ok"] == 4


def test_a_small_sweep_gets_predictions_maps_and_agreement(tmp_path):
    sweep_file = tmp_path / "tiny.yaml"
    sweep_file.write_text(f"""
tiny:
  base: {{file: {REPO / 'scenarios' / 'fig4_damping_5.yaml'}, scenario: fig4_damping_5}}
  overrides: {{duration_s: 0.8}}
  factors:
  - path: environment.stiffness_N_per_m
    values: [500.0, 2000.0]
  - path: controller.damping_N_s_per_m[2]
    values: [5.0, 160.0]
""")
    resolved = resolve_sweep(load_sweep(sweep_file))
    out = tmp_path / "results"
    run_sweep(resolved, out, workers=0, progress=False)
    summary = write_robustness_report(resolved, out)
    table = pd.read_csv(out / "robustness.csv")
    assert len(table) == 4 and (out / "robustness_maps.png").stat().st_size > 10_000
    # D = 5 is below the sampled stability bound at both stiffnesses (D_min = K c / (1 - e),
    # tests/test_robustness_prediction.py): predicted to bounce; D = 160 is not.
    by_damping = table.groupby("controller.damping_N_s_per_m[2]")["predicted_predicted_bounce"]
    assert by_damping.all()[5.0] and not by_damping.any()[160.0]
    assert 0.0 <= summary["agreement_fraction"] <= 1.0
    assert summary["points"] == 4
    # A sweep the reduced model was not developed on is scored out of sample.
    assert summary["reduced_model"]["in_sample"] is False


def test_the_sweeps_the_model_was_developed_on_exist_and_are_scored_in_sample():
    import json

    from hybrid_systems.analysis.reduced_model import DEVELOPED_ON_SWEEPS
    from hybrid_systems.sweep.spec import load_sweep as load

    for name in DEVELOPED_ON_SWEEPS:
        load(REPO / "scenarios" / "sweeps" / "robustness.yaml", name)      # exists
        stored = json.loads((REPO / "docs/figures/robustness" / name / "robustness.json")
                            .read_text())
        assert stored["reduced_model"]["in_sample"] is True, name
    for name in ("robustness_plate", "robustness_d20_speed"):
        stored = json.loads((REPO / "docs/figures/robustness" / name / "robustness.json")
                            .read_text())
        assert stored["reduced_model"]["in_sample"] is False, name
