"""Continuous vs discrete design of D_z, simulated (scenarios/design_comparison.yaml).

Both runs are the Fig. 5 set-up (YuMi, guided spring, modified scheme,
Ts = 0.04 s) with D_z from the continuous (118.81 N s/m) and the discrete
(163.42 N s/m) design. Measured (docs/gain_design.md, section 7): no run
bounces; the continuous D leaves a rebound of 0.18 % of the controlled peak,
the discrete D none; both decay with the slow real pole of the full contact
loop (position rows coupled to the force row), -1.71 1/s (continuous D) and
-1.41 1/s (discrete D), which the simulation reproduces to 0.5 %, so the
larger discrete D settles later. Wall time about 10 s.
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.design import contact_closed_loop, design_force_damping
from hybrid_systems.analysis.kinematics import tcp_jacobian
from hybrid_systems.analysis.simulated import fit_exponential_rate, force_decay_ratios
from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario

FILE = Path(__file__).resolve().parents[1] / "scenarios" / "design_comparison.yaml"
FIG5 = Path(__file__).resolve().parents[1] / "scenarios" / "fig5_designed.yaml"
NAMES = {"continuous": "design_comparison_continuous", "discrete": "design_comparison_discrete"}
# Deadband off and no return to position control: the force then decays freely
# to f_d = 0 and its tail is the loop's slowest pole (with the deadband it
# stops at the deadband's edge, and a return to position control re-loads it).
FREE_DECAY = ("{controller: !ModifiedHybridController {damping_N_s_per_m: [40.0, 40.0, %r], "
              "force_deadband_N: 0.0}, contact_switch: {directions: [z], threshold_N: 0.3, "
              "release_threshold_N: 0.1, return_to_position_after_s: null, "
              "desired_force: [0.0]}}")


def _series_stiffness(env):
    k, kc = env.stiffness_N_per_m, env.contact_stiffness_N_per_m
    return k * kc / (k + kc)


def _designed(scenario, domain):
    q0 = np.asarray(scenario.initial_joint_positions_rad)
    return design_force_damping(
        J=tcp_jacobian(q0), time_constants_s=scenario.velocity_loop.time_constants_s,
        stiffness_N_per_m=[_series_stiffness(scenario.environment)], damping_ratio=[1.0],
        velocity_feedback=[0.0], force_directions=["z"],
        task_directions=scenario.controller.task_directions,
        period_s=scenario.controller.period_s if domain == "discrete" else None,
    ).to_dict()["D_N_s_per_m"][0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for domain, name in NAMES.items():
        scenario = load_scenario(FILE, name)[0]
        out[domain] = run_scenario(scenario, name=name, progress=False,
                                   out_dir=tmp_path_factory.mktemp(name))
    return out


@pytest.fixture(scope="module")
def free_decay_runs(tmp_path_factory):
    out = {}
    for domain, name in NAMES.items():
        d_z = load_scenario(FILE, name)[0].controller.damping_N_s_per_m[2]
        scenario = load_scenario(FILE, name, scenario_text=FREE_DECAY % d_z)[0]
        out[domain] = (scenario, run_scenario(scenario, name=name, progress=False,
                                              out_dir=tmp_path_factory.mktemp(name + "_free")))
    return out


def test_the_file_holds_what_the_design_tool_computes_now():
    fig5 = load_scenario(FIG5, "fig5_designed")[0]
    for domain, name in NAMES.items():
        s = load_scenario(FILE, name)[0]
        assert s.controller.damping_N_s_per_m[2] == pytest.approx(_designed(s, domain), rel=1e-9)
        assert s.gain_design is None
        # Same physics as Fig. 5 (only D differs).
        assert s.environment == fig5.environment
        assert s.velocity_loop == fig5.velocity_loop
        assert s.reference == fig5.reference
        assert s.contact_switch == fig5.contact_switch
        assert s.controller.period_s == fig5.controller.period_s
        assert s.initial_joint_positions_rad == fig5.initial_joint_positions_rad
    # The designs differ as docs/gain_design.md says: 4 K_e a versus the larger sampled value.
    s = load_scenario(FILE, NAMES["continuous"])[0]
    assert _designed(s, "continuous") == pytest.approx(4 * _series_stiffness(s.environment) * 0.03)
    assert _designed(s, "discrete") > 1.3 * _designed(s, "continuous")


def test_neither_design_bounces_and_the_discrete_one_has_no_rebound(runs):
    table = {d: {k: r.metrics[k] for k in ("controlled_peak_force_N", "force_rebound_fraction",
                                            "force_settling_time_s", "contact_onsets")}
             for d, r in runs.items()}
    print(table)
    for r in runs.values():
        assert r.ok
        assert r.metrics["contact_onsets"] == 1
    assert table["discrete"]["force_rebound_fraction"] < 0.02
    assert table["continuous"]["force_rebound_fraction"] > table["discrete"]["force_rebound_fraction"]
    # Both are well below a visible rebound: the slow coupled pole, not the
    # force pair, shapes the tail (see the free-decay test).
    assert table["continuous"]["force_rebound_fraction"] < 0.02
    # The larger discrete D has the slower slow pole, so it settles later.
    assert table["discrete"]["force_settling_time_s"] > table["continuous"]["force_settling_time_s"]


def test_free_force_decay_follows_the_slow_pole_of_the_full_contact_loop(free_decay_runs):
    for domain, (scenario, run) in free_decay_runs.items():
        assert run.ok
        sig = run.signals
        t = sig["time_s"].to_numpy()
        f = np.abs(sig["contact_force_z_N"].to_numpy())
        on_sample = np.abs(t / 0.04 - np.round(t / 0.04)) < 1e-6
        rate, _, residual = fit_exponential_rate(t[on_sample], f[on_sample], start_s=0.8,
                                                 end_s=2.5)
        loop = contact_closed_loop(
            J=tcp_jacobian(np.asarray(scenario.initial_joint_positions_rad)),
            time_constants_s=scenario.velocity_loop.time_constants_s, force_directions=["z"],
            task_directions=scenario.controller.task_directions,
            damping=[scenario.controller.damping_N_s_per_m[2]],
            stiffness_N_per_m=_series_stiffness(scenario.environment),
            position_gain_per_s=0.25 / np.asarray(scenario.velocity_loop.time_constants_s),
            period_s=scenario.controller.period_s)
        z = loop["discrete_poles"]
        z = z[np.abs(z - 1.0) > 1e-6]            # drop the structural poles at 1
        slow = z[np.argmax(np.abs(z))]
        assert abs(slow.imag) < 1e-9
        predicted = np.log(slow.real) / scenario.controller.period_s
        print(domain, "measured", rate, "predicted", predicted, "residual", residual)
        assert rate == pytest.approx(predicted, rel=0.03)
        assert residual < 0.02
        # The same as successive-sample ratios late in the decay.
        t_peak, _, ratios = force_decay_ratios(sig, period_s=0.04, samples=60)
        late = ratios[int(round((1.0 - t_peak) / 0.04)):]
        assert np.median(late) == pytest.approx(slow.real, abs=0.01)
    rates = {}
    for domain, (scenario, run) in free_decay_runs.items():
        sig = run.signals
        t = sig["time_s"].to_numpy()
        f = np.abs(sig["contact_force_z_N"].to_numpy())
        rates[domain] = fit_exponential_rate(t, f, start_s=0.8, end_s=2.5)[0]
    assert rates["discrete"] > rates["continuous"]          # slower decay with the larger D
