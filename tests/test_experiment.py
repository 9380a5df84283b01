"""The paper's experiment (section 5, Figs. 3 to 5) reproduced from the physics.

The criteria are the paper's qualitative results, stated as numbers:
- D = 5 N s/m (Fig. 4) bounces: at least two contact phases;
- D = 40 N s/m (Fig. 3) is damped but oscillates: after its controlled peak
  the contact force rises again by more than 5 % of that peak, with at most
  one re-contact;
- the designed D (Fig. 5, damping ratio 1 at Ts) gives one contact phase and
  a force that does not rise again by 2 % of its peak.
Nothing is scripted: the bounce comes from the plate's mass, the sampled
force loop (unstable at D = 5) and the switch's return to position control
after 0.2 s without contact (docs/experiment.md).
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _run(tmp_path, stem, **text):
    scenario, name, folder = load_scenario(SCENARIOS / f"{stem}.yaml")
    result = run_scenario(scenario, name=name, out_dir=tmp_path / stem, scenario_dir=folder,
                          progress=False)
    assert result.ok, result.metrics
    return result


def _check_figure(stem, m):
    if stem.startswith("fig4"):
        assert m["contact_onsets"] >= 2, m
    elif stem.startswith("fig3"):
        assert m["force_rebound_fraction"] > 0.05, m
        assert m["contact_onsets"] <= 2, m
    else:
        assert m["contact_onsets"] == 1, m
        assert m["force_rebound_fraction"] < 0.02, m
    # Every variant ends in contact, near the deadband, and switched once in time.
    assert m["switch_time_s"] == pytest.approx(0.32, abs=0.041)
    assert abs(m["final_force_N"]) < 0.5


@pytest.fixture(scope="module")
def native_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment")
    return {stem: _run(out, stem) for stem in ("fig3_damping_40", "fig4_damping_5",
                                                "fig5_designed")}


@pytest.mark.parametrize("stem", ["fig3_damping_40", "fig4_damping_5", "fig5_designed"])
def test_native_figures_reproduce_the_papers_behaviour(native_runs, stem):
    _check_figure(stem, native_runs[stem].metrics)


def test_designed_damping_comes_from_the_design_tool(native_runs):
    from hybrid_systems.resolve import resolve_scenario
    result = native_runs["fig5_designed"]
    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    D = resolve_scenario(scenario, folder).scenario.controller.damping_N_s_per_m[2]
    assert result.metrics["designed_D_N_s_per_m"] == [pytest.approx(D)]
    assert result.station.scenario.controller.damping_N_s_per_m[2] == pytest.approx(D)
    # The sampled loop needs much more damping than the continuous design's 4 K T.
    assert D > 1.2 * 4 * 1000.0 * 0.03


def test_switch_happens_on_the_first_sample_after_the_threshold(native_runs):
    s = native_runs["fig5_designed"].signals
    crossing = s.time_s[np.abs(s.contact_force_z_N) > 0.3].iloc[0]
    switch = native_runs["fig5_designed"].metrics["switch_time_s"]
    assert crossing < switch <= crossing + 0.04 + 1e-9
    assert switch / 0.04 == pytest.approx(round(switch / 0.04), abs=1e-6)
    # The force columns hold the controller's samples (logging.measured_force
    # default): the one taken at the switch is the first above the threshold,
    # logged from just after the switch on, and held for one period.
    held = np.abs(s.force_z_N.to_numpy())
    t = s.time_s.to_numpy()
    assert np.all(held[t <= switch + 1e-9] <= 0.3)
    after = (t > switch + 1e-9) & (t <= switch + 0.04 + 1e-9)
    assert held[after][0] > 0.3 and np.ptp(held[after]) == 0.0


def test_native_and_fmu_guided_spring_agree_on_fig5(native_runs, tmp_path):
    fmu = _run(tmp_path, "fig5_designed_fmu")
    _check_figure("fig5_designed_fmu", fmu.metrics)
    a, b = native_runs["fig5_designed"].signals, fmu.signals
    assert len(a) == len(b)
    after = a.time_s.to_numpy() > native_runs["fig5_designed"].metrics["switch_time_s"]
    diff = a.contact_force_z_N.to_numpy()[after] - b.contact_force_z_N.to_numpy()[after]
    rms = float(np.sqrt(np.mean(diff ** 2)))
    print(f"fig5 native vs FMU contact force after the switch: max {np.abs(diff).max():.4f} N, "
          f"RMS {rms:.4f} N")
    assert np.abs(diff).max() < 0.2
    assert rms < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("stem", ["fig3_damping_40_fmu", "fig4_damping_5_fmu"])
def test_fmu_figures_reproduce_the_papers_behaviour(tmp_path, stem):
    _check_figure(stem, _run(tmp_path, stem).metrics)


def test_two_runs_give_identical_signals(tmp_path):
    scenario, name, folder = load_scenario(SCENARIOS / "test_scenarios.yaml", "OneOfEverything",
                                           scenario_text="{duration_s: 0.5}")
    runs = [run_scenario(scenario, name=name, out_dir=tmp_path / f"run{i}", scenario_dir=folder,
                         progress=False) for i in range(2)]
    a, b = (r.signals for r in runs)
    assert a.shape == b.shape and len(a) > 100
    assert a.equals(b)
    # The noise is on, so identical signals mean the seed is honoured.
    assert a.force_x_N.std() > 0
    texts = [(tmp_path / f"run{i}" / "signals.csv").read_text() for i in range(2)]
    assert texts[0] == texts[1]
