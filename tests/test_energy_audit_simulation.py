"""Inequality (26) audited on a simulated contact run (Fig. 5 scenario, 1.5 s).

``analysis.simulated.energy_audit_of_run`` forms tau_e = J^T (f_d - f_ext)
from the logged F/T wrench. Measured (docs/analysis.md): over the whole run
the margin falls to -3.4 mJ at t = 0.378 s (the approach and the impact are
driven by the position loop, which is no part of the supply rate); from the
switch to force control (0.322 s) it is -0.60 mJ, at the same instant, while
the arm still carries the approach's joint velocity; from t = 0.4 s on the
inequality holds. Wall time about 3 s.
"""

import copy
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from hybrid_systems.analysis.bounds import alpha_2_bound, yumi_mass_matrix
from hybrid_systems.analysis.kinematics import tcp_jacobian
from hybrid_systems.analysis.simulated import energy_audit_of_run, simulate_scenario
from hybrid_systems.errors import ConfigError
from hybrid_systems.scenario import load_scenario

FIG5 = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed.yaml"


@pytest.fixture(scope="module")
def run():
    scenario = load_scenario(FIG5, "fig5_designed", scenario_text=(
        "{duration_s: 1.5, logging: {measured_force: every_sample}}"))[0]
    station, signals = simulate_scenario(scenario)
    t = signals["time_s"].to_numpy()
    switch = float(t[np.nonzero(signals["mode"].to_numpy() > 0.5)[0][0]])
    return station.scenario, signals, switch


def test_supply_is_the_power_the_environment_delivers(run):
    """Second method: -int f . v_tcp with v_tcp from differentiating the logged TCP path."""
    scenario, signals, _ = run
    audit, info = energy_audit_of_run(signals, scenario, force_source="contact")
    t = signals["time_s"].to_numpy()
    p = signals[["tcp_x_m", "tcp_y_m", "tcp_z_m"]].to_numpy()
    f = signals[["contact_force_x_N", "contact_force_y_N", "contact_force_z_N"]].to_numpy()
    v = np.gradient(p, t, axis=0)
    power = -np.einsum("ti,ti->t", f, v)          # f: the tool on the plate; -f on the tool
    supply = cumulative_trapezoid(power, t, initial=0.0)
    scale = np.abs(supply).max()
    assert scale > 1e-4                            # a real exchange of energy (J)
    assert np.abs(audit.supply_integral - supply).max() < 0.05 * scale
    # The sensor (gravity- and inertia-compensated) tells the same story.
    sensor, _ = energy_audit_of_run(signals, scenario, force_source="sensor")
    assert np.abs(sensor.supply_integral - audit.supply_integral).max() < 0.05 * scale


def test_alpha_2_is_eq_25_over_the_run(run):
    scenario, signals, _ = run
    _, info = energy_audit_of_run(signals, scenario, posture_stride=25)
    q = signals[[f"q_{i}" for i in range(7)]].to_numpy()[::25]
    d = [4.0, 4.0, 4.0, 40.0, 40.0, scenario.controller.damping_N_s_per_m[2]]
    expected = alpha_2_bound(tcp_jacobian(q), yumi_mass_matrix(q), d).alpha_2
    assert info["alpha_2"] == pytest.approx(expected, rel=1e-12)
    assert info["damping"] == pytest.approx(d)
    assert 0.1 < info["alpha_2"] < 0.2                 # docs: 0.146 at home


def test_worst_margin_of_inequality_26(run):
    scenario, signals, switch = run
    whole, _ = energy_audit_of_run(signals, scenario)
    contact, _ = energy_audit_of_run(signals, scenario, start_s=switch)
    settled, _ = energy_audit_of_run(signals, scenario, start_s=0.4)
    print("whole", whole.to_dict(), "from switch", contact.to_dict(), "from 0.4 s",
          settled.to_dict())
    # Findings, not assumptions: (26) fails while the approach's motion is still
    # in the arm and holds once the force loop alone acts.
    assert not whole.holds and whole.worst_margin < -1e-3
    assert not contact.holds and contact.worst_margin < -1e-4
    assert switch < contact.worst_time_s < 0.4
    assert settled.holds
    assert settled.supply_integral[-1] > 1e-4


def test_bad_window_and_source_are_typed_errors(run):
    scenario, signals, _ = run
    with pytest.raises(ConfigError, match="start_s"):
        energy_audit_of_run(signals, scenario, start_s=10.0)
    with pytest.raises(ConfigError, match="force_source"):
        energy_audit_of_run(signals, scenario, force_source="magic")


def test_sensor_audit_refuses_a_log_of_held_controller_samples(run):
    scenario, signals, _ = run
    held = copy.deepcopy(scenario)
    held.logging.measured_force = "controller_samples"
    with pytest.raises(ConfigError, match="logging.measured_force"):
        energy_audit_of_run(signals, held, force_source="sensor")
    # The contact force is logged every sample either way.
    energy_audit_of_run(signals, held, force_source="contact")
