"""The runner: results written, replay without a server, build errors as input errors."""

from pathlib import Path

import pytest

from hybrid_systems.runner import ScenarioBuildError, build_station, run_scenario
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_html_replay_starts_no_server(tmp_path, monkeypatch):
    import pydrake.geometry

    class NoServer:
        def __init__(self, *args, **kwargs):
            raise AssertionError("a Meshcat server was started for --html")

    monkeypatch.setattr(pydrake.geometry, "Meshcat", NoServer)
    scenario, name, folder = load_scenario(SCENARIOS / "test_scenarios.yaml", "Defaults",
                                           scenario_text="{duration_s: 0.1}")
    result = run_scenario(scenario, name=name, out_dir=tmp_path, scenario_dir=folder,
                          html=True, progress=False)
    assert result.ok
    html = (tmp_path / "replay.html").read_text()
    assert "<html" in html[:500].lower() and "http://" not in html and "https://" not in html


def test_drake_build_errors_are_reported_as_input_errors(monkeypatch):
    import hybrid_systems.runner as runner

    def refuse(*args, **kwargs):
        raise RuntimeError("Box dimensions must be positive")  # what Drake says

    scenario, _, folder = load_scenario(SCENARIOS / "fig5_designed.yaml")
    monkeypatch.setattr(runner, "MakeHybridStation", refuse)
    with pytest.raises(ScenarioBuildError, match="Drake could not build the scenario: Box"):
        build_station(resolve_scenario(scenario, folder))
