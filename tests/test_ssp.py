"""The experiment as an SSP package (hybrid_systems/ssp.py, `hybrid-sim export-ssp`), run in
DNV's libcosim (libcosimpy, a test dependency) and checked against the project's Drake run."""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from hybrid_systems.cli import main
from hybrid_systems.ssp import (compare_with_drake, drake_comparison_observables,
                                run_ssp_libcosim)

pytest.importorskip("libcosimpy")
ROOT = Path(__file__).resolve().parents[1]
FIG5_FMU = ROOT / "scenarios" / "fig5_designed_fmu.yaml"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
SHORT = "{duration_s: 0.6}"  # the approach, the impact (0.29 s), the switch (0.32 s), the decay


def _export(tmp_path, *extra, scenario="fig5_designed_fmu", file=FIG5_FMU, text=SHORT):
    out = tmp_path / f"{scenario}.ssp"
    args = ["export-ssp", str(file), "--scenario", scenario, "--out", str(out), *extra]
    if text is not None:
        args += ["--scenario_text", text]
    assert main(args) == 0
    return out


def _ssv(archive, component):
    root = ET.fromstring(zipfile.ZipFile(archive).read(f"resources/{component}.ssv"))
    return {p.get("name"): float(p[0].get("value")) for p in root.iter(f"{SSV}Parameter")}


@pytest.fixture(scope="module")
def fig5_ssp(tmp_path_factory):
    return _export(tmp_path_factory.mktemp("ssp"))


@pytest.fixture(scope="module")
def drake_fig5(tmp_path_factory):
    """The project's Drake run of the same scenario and duration."""
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    scenario, name, folder = load_scenario(FIG5_FMU, "fig5_designed_fmu", scenario_text=SHORT)
    result = run_scenario(scenario, name=name, out_dir=tmp_path_factory.mktemp("drake"),
                          scenario_dir=folder, progress=False, plot=False, write_signals=False)
    assert result.ok
    return result


def test_the_package_is_ssp_1_0_with_four_fmus_and_their_parameters(fig5_ssp, drake_fig5):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(fig5_ssp))  # validates against fmpy's SSP 1.0 schemas
    assert [e.name for e in ssd.system.elements] == ["arm", "controller", "reference",
                                                      "environment"]
    assert len(ssd.system.connections) == 13 + 3 * 7 + 6 + 3
    names = set(zipfile.ZipFile(fig5_ssp).namelist())
    assert {f"resources/{c}.{x}" for c in ("arm", "controller", "reference", "environment")
            for x in ("fmu", "ssv")} <= names
    # the designed D of the resolved scenario, the same chain for arm and controller
    resolved = drake_fig5.station.resolved
    controller, arm = _ssv(fig5_ssp, "controller"), _ssv(fig5_ssp, "arm")
    assert controller["damping_z"] == pytest.approx(resolved.damping_per_direction["z"])
    chain = {k: v for k, v in controller.items() if k.startswith("chain_")}
    assert len(chain) == 8 * 12 + 7 * 3 and all(arm[k] == v for k, v in chain.items())
    assert arm["output_lead"] == 1.0
    environment = _ssv(fig5_ssp, "environment")
    assert environment["spring_stiffness"] == 1000.0 and environment["contact_damping"] == 100.0


def test_libcosim_applies_every_parameter_of_the_package(fig5_ssp):
    """libcosim only warns when a parameter of an SSV does not apply: read them back."""
    expected = {c: _ssv(fig5_ssp, c) for c in ("arm", "controller", "reference")}
    observe = {c: list(v) for c, v in expected.items()}
    result = run_ssp_libcosim(fig5_ssp, observe=observe, duration_s=0.002)
    for component, values in expected.items():
        for name, value in values.items():
            assert result[(component, name)][-1] == value, (component, name)


def test_libcosim_gives_the_drake_fig5_run(fig5_ssp, drake_fig5):
    """Without Drake or Python in the loop, the Fig. 5 force and joint motion of the Drake
    run (ideal velocity loop, the guided-spring FMU) to the tolerances docs/fmus.md states."""
    result = run_ssp_libcosim(fig5_ssp, observe=drake_comparison_observables())
    assert result["time_s"][-1] == pytest.approx(0.6)
    diff = compare_with_drake(drake_fig5.signals, result)
    assert diff["samples"] >= 140
    assert diff["joint_position_max_rad"] < 1e-6
    assert diff["tcp_z_max_m"] < 2e-7
    assert diff["force_max_N[0,0.28)"] < 1e-9  # free motion: no force in either
    assert diff["force_max_N[0.28,0.4)"] < 0.15  # the impact and the switch
    assert diff["force_max_N[0.4,1)"] < 0.01
    force = result[("environment", "contact_force")]
    assert force.max() > 1.0  # there was contact


def test_without_the_lead_the_loop_is_one_step_late(tmp_path, drake_fig5):
    """The Jacobi coupling's extra step shows: 100x the joint difference."""
    archive = _export(tmp_path, "--no-output-lead")
    assert _ssv(archive, "arm")["output_lead"] == 0.0
    result = run_ssp_libcosim(archive, observe=drake_comparison_observables())
    diff = compare_with_drake(drake_fig5.signals, result, lead_steps=0)
    assert diff["joint_position_max_rad"] > 1e-5


def test_a_native_guided_spring_becomes_the_guided_spring_fmu(tmp_path):
    archive = _export(tmp_path, scenario="fig5_designed",
                      file=ROOT / "scenarios" / "fig5_designed.yaml", text="{duration_s: 0.05}")
    from hybrid_systems.config import GuidedSpring

    env = _ssv(archive, "environment")
    assert env["contact_stiffness"] == GuidedSpring().contact_stiffness_N_per_m
    md = zipfile.ZipFile(archive).read("SystemStructure.ssd").decode()
    assert 'stopTime="0.05"' in md


@pytest.mark.parametrize("override,field", [
    ("{velocity_loop: !PiVelocityLoop {}}", "velocity_loop"),
    ("{environment: !Wall {}}", "environment"),
    ("{controller: !AdmittanceController {}}", "controller"),
])
def test_what_the_package_cannot_hold_is_a_clear_error(tmp_path, capsys, override, field):
    out = tmp_path / "x.ssp"
    code = main(["export-ssp", str(FIG5_FMU), "--out", str(out), "--scenario_text", override])
    err = capsys.readouterr().err
    assert code == 2 and field in err, err
    assert not out.exists()


def test_a_wrong_component_name_is_named(fig5_ssp):
    from hybrid_systems.ssp import SspError

    with pytest.raises(SspError, match="no component 'robot'"):
        run_ssp_libcosim(fig5_ssp, observe={"robot": ["q_1"]}, duration_s=0.002)
    with pytest.raises(SspError, match="no variable 'q_9'"):
        run_ssp_libcosim(fig5_ssp, observe={"arm": ["q_9"]}, duration_s=0.002)


def test_the_benchmark_runs_and_reports_its_ratio(tmp_path):
    """Smoke test of benchmarks/bench_ssp_libcosim.py (no timing asserted)."""
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_ssp_libcosim import main

    out = tmp_path / "b.json"
    assert main(["--repeats", "1", "--duration", "0.05", "--out", str(out)]) == 0
    import json
    data = json.loads(out.read_text())
    assert set(data["libcosim_over_drake"]) == {"libcosim", "libcosim_no_observer"}
    assert data["libcosim_over_drake"]["libcosim"] > 0
    assert data["agreement"]["samples"] >= 10


def test_a_decoupled_scenario_runs_in_libcosim_like_its_drake_run(tmp_path):
    """The SSP takes its controller from the station's Python controller, so a
    decoupled scenario exports with scheme = 3 and its force_pseudo_inverse, and
    libcosim gives its Drake run to the modified scheme's tolerances above."""
    from hybrid_systems.runner import run_scenario
    from hybrid_systems.scenario import load_scenario

    text = "{duration_s: 0.6, controller: !DecoupledHybridController {period_s: 0.04}}"
    archive = _export(tmp_path, text=text)
    controller = _ssv(archive, "controller")
    assert controller["scheme"] == 3.0
    assert controller["force_pinv_damping"] == 0.02
    assert controller["force_manipulability_threshold"] == 0.02
    scenario, name, folder = load_scenario(FIG5_FMU, "fig5_designed_fmu", scenario_text=text)
    drake = run_scenario(scenario, name=name, out_dir=tmp_path / "drake", scenario_dir=folder,
                         progress=False, plot=False, write_signals=False)
    assert drake.ok
    assert controller["damping_z"] == pytest.approx(drake.station.resolved.damping_per_direction["z"])
    result = run_ssp_libcosim(archive, observe=drake_comparison_observables())
    diff = compare_with_drake(drake.signals, result)
    assert diff["samples"] >= 140
    assert diff["joint_position_max_rad"] < 1e-6
    assert diff["tcp_z_max_m"] < 2e-7
    assert diff["force_max_N[0,0.28)"] < 1e-9
    assert diff["force_max_N[0.28,0.4)"] < 0.15
    assert diff["force_max_N[0.4,1)"] < 0.01
    assert result[("environment", "contact_force")].max() > 1.0


def test_an_fmi3_package_holds_fmi3_fmus(tmp_path):
    """--fmi-version 3 (for importers with FMI 3.0; libcosimpy 0.0.6 cannot run it)."""
    archive = _export(tmp_path, "--fmi-version", "3", text="{duration_s: 0.05}")
    with zipfile.ZipFile(archive) as zf:
        for component in ("arm", "controller", "reference", "environment"):
            inner = zipfile.ZipFile(__import__("io").BytesIO(zf.read(f"resources/{component}.fmu")))
            root = ET.fromstring(inner.read("modelDescription.xml"))
            expected = "2.0" if component == "environment" else "3.0"  # the scenario's own FMU
            assert root.get("fmiVersion") == expected, component
