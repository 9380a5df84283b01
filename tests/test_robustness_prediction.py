"""predict_force_loop: the design models evaluated at the plant's true values."""

import copy
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.robustness import predict_force_loop
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _resolved(stem, **changes):
    scenario, _, folder = load_scenario(SCENARIOS / f"{stem}.yaml")
    for path, value in changes.items():
        target = scenario
        *parents, leaf = path.split(".")
        for part in parents:
            target = getattr(target, part)
        setattr(target, leaf, value)
    return resolve_scenario(scenario, folder)


def test_the_designed_loop_has_its_double_pole_and_the_coupled_slow_pole():
    p = predict_force_loop(_resolved("fig5_designed"))
    # docs/gain_design.md: the sampled design puts a double real pole at z = 0.578.
    assert p.one_d_spectral_radius == pytest.approx(0.578, abs=5e-4)
    assert p.one_d_damping_ratio == pytest.approx(1.0, abs=1e-6)
    # docs/full_loop_design.md: c = 0.659 and the slow pole at -1.41 1/s (the
    # Fig. 5 run's measured decay).
    assert p.coupling == pytest.approx(0.6592, abs=1e-4)
    assert p.full_loop_slow_pole_per_s == pytest.approx(-1.414, abs=2e-3)
    assert p.predicted_stable and not p.predicted_bounce and not p.predicted_oscillation


def test_the_papers_trial_and_error_gains_are_classified_as_the_figures_show():
    bounce = predict_force_loop(_resolved("fig4_damping_5"))
    assert bounce.predicted_bounce and bounce.one_d_spectral_radius > 1.0
    ring = predict_force_loop(_resolved("fig3_damping_40"))
    assert ring.predicted_stable and ring.predicted_oscillation


def test_the_stability_boundary_is_where_the_hand_derivation_puts_it():
    # Sampled 1-D loop (docs/gain_design.md): z^2 - alpha z + beta + k (b z + c)
    # with k = K/D; |z| = 1 is reached at det = beta + k c = 1, i.e.
    # D_min = K c / (1 - beta). With T = 0.03, Ts = 0.04, P = 0:
    T, Ts, K = 0.03, 0.04, 1000.0 * 1e5 / 101000.0
    e = np.exp(-Ts / T)
    b = Ts - T * (1 - e)
    c = T * (1 - e) ** 2 - b * e
    D_min = K * c / (1 - e)
    # The README's 15.7 N s/m is this bound at K = 1000 N/m (the spring alone).
    assert 1000.0 * c / (1 - e) == pytest.approx(15.7, abs=0.05)
    above = predict_force_loop(_resolved("fig4_damping_5",
                                         **{"controller.damping_N_s_per_m": [40, 40, D_min * 1.01]}))
    below = predict_force_loop(_resolved("fig4_damping_5",
                                         **{"controller.damping_N_s_per_m": [40, 40, D_min * 0.99]}))
    assert above.one_d_spectral_radius < 1.0 < below.one_d_spectral_radius


def test_a_misestimated_stiffness_is_evaluated_at_the_truth():
    # Designed for 1000 N/m, the plant is 4x stiffer: the prediction uses the truth.
    resolved = _resolved("fig5_designed", **{"environment.stiffness_N_per_m": 4000.0,
                                             "gain_design.stiffness_estimate_N_per_m": [990.099]})
    p = predict_force_loop(resolved)
    assert p.true_stiffness_N_per_m == pytest.approx(4000.0 * 1e5 / 104000.0)
    assert p.damping_N_s_per_m == pytest.approx(predict_force_loop(
        _resolved("fig5_designed")).damping_N_s_per_m, rel=1e-4)


def test_a_compliant_sweep_is_refused_by_name_and_pointed_to_its_study():
    from hybrid_systems.errors import ConfigError
    from hybrid_systems.robustness import prediction_table
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    sweep = resolve_sweep(load_sweep(SCENARIOS / "sweeps" / "compliant_model_check.yaml",
                                     "compliant_admittance"))
    with pytest.raises(ConfigError) as info:
        prediction_table(sweep)
    assert info.value.field == "controller"
    assert info.value.value == "AdmittanceController"
    assert "studies/compliant_model_check.py" in str(info.value)
