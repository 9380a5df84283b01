"""The integrator example in examples/ runs, and its numbers are the project's own."""

import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_systems import config as cfg
from hybrid_systems.resolve import resolve_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "compose_your_own_diagram.py"


def _run(*args):
    proc = subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True, text=True,
                          timeout=300, cwd=EXAMPLE.parent.parent)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return dict(item.split("=") for item in proc.stdout.split())


def test_hand_composed_diagram_touches_switches_and_rests_on_the_wall():
    values = _run("--duration", "3.0")
    # The approach covers the 4 mm gap at 0.02 m/s in 0.2 s; the lagging arm
    # and the 0.3 N threshold (0.15 mm at 2000 N/m) make it later, one
    # controller sample (0.04 s) at a time.
    switch = float(values["switch_time_s"])
    assert 0.2 < switch < 0.6
    # f_d = 0 with a 0.3 N deadband: the tool rests on the wall at |f| just
    # above 0.3 N (docs/controller.md, deadband), pushing down (f_z < 0).
    assert -0.45 < float(values["final_force_z_N"]) < -0.29
    # The design on the integrator's plant equals the scenario path's design
    # of the same wall stiffness (one design, two routes to it).
    scenario = cfg.Scenario(environment=cfg.Wall(contact_stiffness_N_per_m=2000.0),
                            gain_design=cfg.GainDesignConfig())
    D = resolve_scenario(scenario).scenario.controller.damping_N_s_per_m[2]
    assert float(values["designed_D"]) == pytest.approx(D, rel=1e-5)
