"""The explicit-coupling criterion: algebra, limits, and actual runs on both
sides of the predicted stiffness limit (SpringDamperWall FMU)."""

import math
from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.environments.coupling import coupling_map, explicit_coupling_stability
from hybrid_systems.parts.environments.fmu_environment import fmu_coupling_verdict
from hybrid_systems.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def test_the_lifted_map_has_the_roots_of_the_cubic():
    k, c, m, h, ks, bs = 1e6, 20.0, 2.0, 1e-3, 2e7, 1e4
    a_s, b_s, al, be = h * h * ks / m, h * bs / m, h * h * k / m, h * c / m
    roots = np.roots([1 + a_s + b_s, -(2 + b_s), 1 + al + be, -be])
    eig = np.linalg.eigvals(coupling_map(k, c, m, h, servo_stiffness_N_per_m=ks,
                                         servo_damping_N_s_per_m=bs))
    assert sorted(np.abs(roots)) == pytest.approx(sorted(np.abs(eig)), rel=1e-9)


def test_an_undamped_free_mass_on_a_delayed_spring_is_always_unstable():
    # z (z^2 - 2 z + 1 + alpha): |z|^2 = 1 + alpha.
    for k in (1.0, 1e3, 1e6):
        v = explicit_coupling_stability(k, 0.0, 2.0, 1e-3)
        assert not v.stable
        assert v.spectral_radius == pytest.approx(math.sqrt(1 + k * 1e-6 / 2.0), rel=1e-9)
    assert explicit_coupling_stability(0.0, 0.0, 2.0, 1e-3).stable   # the free mass drifts


def test_the_limit_separates_stable_from_unstable_and_grows_with_damping():
    v = explicit_coupling_stability(1e4, 20.0, 5.0, 1e-3)
    limit = v.stiffness_limit_N_per_m
    assert 0 < limit < math.inf
    assert explicit_coupling_stability(0.99 * limit, 20.0, 5.0, 1e-3).stable
    assert not explicit_coupling_stability(1.01 * limit, 20.0, 5.0, 1e-3).stable
    assert explicit_coupling_stability(1e4, 100.0, 5.0, 1e-3).stiffness_limit_N_per_m > limit
    # A longer communication step is less stable.
    assert explicit_coupling_stability(1e4, 20.0, 5.0, 2e-3, plant_steps=2) \
        .stiffness_limit_N_per_m < limit


def test_bad_inputs_are_config_errors():
    with pytest.raises(ConfigError, match="effective_mass_kg"):
        explicit_coupling_stability(1e4, 20.0, 0.0, 1e-3)
    with pytest.raises(ConfigError, match="extrapolation"):
        explicit_coupling_stability(1e4, 20.0, 1.0, 1e-3, extrapolation="cubic")


def test_shipped_fmu_scenarios_and_the_finding():
    from hybrid_systems.scenario import load_scenario
    s, _, folder = load_scenario(REPO / "scenarios" / "fig5_designed_fmu.yaml")
    assert fmu_coupling_verdict(s, scenario_dir=folder).stable
    s, _, folder = load_scenario(REPO / "scenarios" / "test_scenarios.yaml", "Defaults",
                                 scenario_text="{environment: !FmuEnvironment {fmu_path: "
                                 "fmus/SpringDamperWall_fmi2.fmu, parameters: [{name: "
                                 "stiffness, value: 1.0e+9, unit: N/m}]}}",
                                 allow_unstable_coupling=True)
    v = fmu_coupling_verdict(s, scenario_dir=folder)
    assert not v.stable and v.stiffness_limit_N_per_m < 1e9


def _wall_run(tmp_path, stiffness, *, run=True):
    from hybrid_systems.health import HealthConfig
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario
    text = ("{duration_s: 0.6, environment: !FmuEnvironment {fmu_path: "
            "fmus/SpringDamperWall_fmi2.fmu, parameters: [{name: stiffness, value: "
            f"{stiffness:.6e}, unit: N/m}}, {{name: damping, value: 20.0, unit: N.s/m}}]}}}}")
    s, name, folder = load_scenario(REPO / "scenarios" / "test_scenarios.yaml", "Defaults",
                                    scenario_text=text, allow_unstable_coupling=True)
    verdict = fmu_coupling_verdict(s, scenario_dir=folder)
    if not run:
        return verdict, None
    s.health = HealthConfig(stop_on_violation=False)   # record every check to the end
    result = run_scenario(s, name=name, out_dir=tmp_path / f"k{stiffness:g}",
                          scenario_dir=folder, progress=False)
    return verdict, result


def test_runs_on_both_sides_of_the_predicted_limit(tmp_path):
    low, _ = _wall_run(tmp_path, 1.0, run=False)
    limit = low.stiffness_limit_N_per_m
    below, run_below = _wall_run(tmp_path, 0.5 * limit)
    above, run_above = _wall_run(tmp_path, 5.0 * limit)
    assert below.stable and not above.stable
    hb, ha = run_below.metrics["health"], run_above.metrics["health"]
    print(f"limit {limit:.4g} N/m; below: {hb['environment_passivity']}, "
          f"peak {run_below.metrics['peak_contact_force_N']:.4g} N; above: "
          f"{ha['environment_passivity']}, peak {run_above.metrics['peak_contact_force_N']:.4g} N")
    assert hb["environment_passivity"]["passed"] and hb["tcp_speed"]["passed"]
    assert not ha["environment_passivity"]["passed"]
    assert run_below.metrics["status"] == "ok"
    assert run_above.metrics["status"] == "failed"
    assert "environment_passivity" in run_above.metrics["reason"]
