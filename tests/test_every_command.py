"""Every command on every shipped scenario (issue 19): exit 0, or exit 2 with a
documented reason, never 1 (an internal error).

The commands run in-process through ``cli.main`` (no subprocess start-up per
call). ``validate`` runs on every scenario of every file in scenarios/*.yaml by
default; ``design``, ``analyze`` and ``diagram`` (which writes the .dot, i.e.
builds the whole station) run on one scenario of each controller kind and
task by default and on all of them under ``-m slow`` (a hybrid ``design`` or
``analyze`` takes 10-20 s: the full-loop designs and the stability maps).
"""

import contextlib
import io
from pathlib import Path

import pytest

from hybrid_systems.cli import EXIT_BAD_INPUT, EXIT_OK, main
from hybrid_systems.scenario_file import list_scenarios

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml"))
SHIPPED = [(path, name) for path in SCENARIO_FILES for name, _ in list_scenarios(path)]

#: (command, reason in the message) of every documented exit 2 on a shipped
#: scenario: a gain design needs a stiffness, and these scenarios run in free motion.
FREE_MOTION = "a NoEnvironment environment has no stiffness"
EXPECTED_EXIT_2 = {
    "design": {name: FREE_MOTION for path, name in SHIPPED
               if path.name.startswith(("free_motion", "instability_"))},
}

#: The default set: the compliant kinds with and without a task, and a free-motion
#: scenario (a hybrid design or analyze takes 10-20 s: the modified scheme's on
#: fig5_designed are tests/test_cli.py's, the classical design on the assembly task is
#: test_hybrid_gain_design_on_the_assembly_task below; every kind on every scenario:
#: the slow test).
REPRESENTATIVE = {
    "assembly_admittance_designed_offset_1mm", "assembly_impedance_offset_1mm",
    "guided_spring_admittance_designed", "guided_spring_impedance_trial_and_error",
    "free_motion_tracking",
}


def _run(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _args(command, path, name, tmp_path):
    extra = {"design": ["--out", tmp_path], "analyze": ["--out", tmp_path],
             "diagram": ["--out-dir", tmp_path], "validate": []}[command]
    return [command, path, "--scenario", name, *extra]


def _check(command, path, name, tmp_path):
    code, _, err = _run(*_args(command, path, name, tmp_path))
    expected = EXPECTED_EXIT_2.get(command, {}).get(name)
    if expected is None:
        assert code == EXIT_OK, f"{command} {path.name}:{name} exited {code}: {err}"
    else:
        assert code == EXIT_BAD_INPUT and expected in err, (command, name, code, err)


def _ids(cases):
    return [f"{p.stem}:{n}" for p, n in cases]


@pytest.mark.parametrize("path, name", SHIPPED, ids=_ids(SHIPPED))
def test_validate_every_shipped_scenario(path, name, tmp_path):
    _check("validate", path, name, tmp_path)


DEFAULT = [(p, n) for p, n in SHIPPED if n in REPRESENTATIVE]


def test_the_default_set_covers_both_compliant_kinds_and_free_motion():
    from hybrid_systems.resolve import controller_variant
    from hybrid_systems.scenario import load_scenario
    kinds = {controller_variant(load_scenario(p, n)[0].controller) for p, n in DEFAULT}
    assert {"admittance", "impedance"} <= kinds
    assert len(DEFAULT) == len(REPRESENTATIVE)


@pytest.mark.parametrize("command", ["design", "analyze", "diagram"])
@pytest.mark.parametrize("path, name", DEFAULT, ids=_ids(DEFAULT))
def test_every_command_on_one_scenario_of_each_kind(command, path, name, tmp_path):
    _check(command, path, name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("command", ["design", "analyze", "diagram"])
@pytest.mark.parametrize("path, name", SHIPPED, ids=_ids(SHIPPED))
def test_every_command_on_every_shipped_scenario(command, path, name, tmp_path):
    _check(command, path, name, tmp_path)


# --------------------------------------------------------------------------
# The failures of issue 19, one by one

PEG = ROOT / "scenarios" / "assembly_peg_in_hole.yaml"


@pytest.mark.parametrize("ratio", ["[0.3]", pytest.param("[0.3, 0.3, 0.3]",
                                                          marks=pytest.mark.slow)])
def test_hybrid_gain_design_on_the_assembly_task(ratio, tmp_path):
    # One ratio stands for the three force rows (x, y compliant, z); three equal ones
    # used to fail in the multi-row continuous design ("give one damping ratio").
    code, out, err = _run("design", PEG, "--scenario", "assembly_classical_offset_1mm",
                          "--scenario_text", f"{{gain_design: {{damping_ratio: {ratio}, "
                                             f"domain: discrete}}}}", "--out", tmp_path,
                          "--json")
    assert code == EXIT_OK, err
    import json
    data = json.loads(out)
    assert data["force_directions"] == ["x", "y", "z"]
    # The sampled 1-D rule at 1e5 N/m, Ts = 4 ms, ratio 0.3: the scenario's own D.
    assert data["D_N_s_per_m"] == pytest.approx([1458.3] * 3, abs=0.05)


def test_admittance_design_reports_b(tmp_path):
    code, out, err = _run("design", PEG, "--scenario", "assembly_admittance_designed_offset_1mm",
                          "--out", tmp_path)
    assert code == EXIT_OK, err
    assert "designed B (N s/m) of the admittance per force direction ['x', 'y', 'z']: " \
           "1460.38, 1460.38, 1460.38" in out


def test_analyze_of_a_compliant_controller_reports_its_rows(tmp_path):
    import json
    code, out, err = _run("analyze", PEG, "--scenario", "assembly_admittance_designed_offset_1mm",
                          "--out", tmp_path, "--json")
    assert code == EXIT_OK, err
    data = json.loads(out)
    assert data["controller_kind"] == "admittance" and data["stable"]
    # Against the contact (1e5 N/m) the designed rows have the ratio they were
    # designed for: a second computation of the design (eigenvalues of the row loop).
    contact = [r for r in data["rows"] if r["env_stiffness"] == 1e5]
    assert {r["direction"] for r in contact} == {"x", "y", "z"}
    assert all(r["least_damping_ratio"] == pytest.approx(0.3, abs=1e-6) for r in contact)


@pytest.mark.parametrize("path, name, text", [
    (ROOT / "scenarios" / "fig5_designed_fmu.yaml", "fig5_designed_fmu",
     "{environment: {communication_step_s: 0.002}}"),
    (PEG, "assembly_admittance_offset_1mm", "{environment: {lateral_offset_m: [0.002, 0.0]}}"),
    (PEG, "assembly_admittance_offset_1mm", "{controller: {mass_kg: [2.0, 2.0, 2.0]}}"),
    (PEG, "assembly_impedance_offset_1mm", "{controller: {stiffness_N_per_m: [1.0, 1.0, 1.0]}}"),
    (ROOT / "scenarios" / "test_scenarios.yaml", "OneOfEverythingSerialArm",
     "{robot: {tcp_frame: tcp}}"),
])
def test_untagged_overrides_keep_the_base_class(path, name, text):
    from hybrid_systems.scenario import load_scenario
    base = load_scenario(path, name)[0]
    code, _, err = _run("validate", path, "--scenario", name, "--scenario_text", text)
    assert code == EXIT_OK, err
    changed = load_scenario(path, name, scenario_text=text)[0]
    assert type(changed.environment) is type(base.environment)
    assert type(changed.controller) is type(base.controller)
    assert type(changed.robot) is type(base.robot)


def test_an_untagged_override_with_a_wrong_key_names_the_base_class():
    code, _, err = _run("validate", PEG, "--scenario", "assembly_impedance_offset_1mm",
                        "--scenario_text", "{environment: {nonsense_m: 1.0}}")
    assert code == EXIT_BAD_INPUT
    assert "environment.nonsense_m" in err and "PegInHole" in err


@pytest.mark.parametrize("command", ["run", "validate"])
def test_a_sweep_file_is_pointed_to_sweep(command, tmp_path):
    sweep = ROOT / "scenarios" / "sweeps" / "sweep_fig5.yaml"
    argv = [command, sweep, "--scenario", "fig5_tvr_mismatch"]
    if command == "run":
        argv += ["--out", tmp_path]
    code, _, err = _run(*argv)
    assert code == EXIT_BAD_INPUT
    assert "is a sweep file" in err and "hybrid-sim sweep" in err
    code, _, err = _run("validate", sweep)
    assert code == EXIT_BAD_INPUT and "is a sweep file" in err


# --------------------------------------------------------------------------
# Validation once per command (issue 18 item 3): `analyze` and `design` validate
# at load, as `run` does, and resolve without validating again.

COMPLIANCE = ROOT / "scenarios" / "assembly_guided_spring_compliance.yaml"
FREE = ROOT / "scenarios" / "free_motion_tracking.yaml"


def _count_validations(monkeypatch):
    """Counts the whole-scenario validations and the gain-design-only ones."""
    from hybrid_systems import resolve, scenario, scenario_analysis, validation
    calls = {"scenario": 0, "gain_design": 0}

    def whole(*args, **kwargs):
        calls["scenario"] += 1
        return validation.validate_scenario(*args, **kwargs)

    def gain_design(*args, **kwargs):
        calls["gain_design"] += 1
        return validation.validate_gain_design(*args, **kwargs)

    monkeypatch.setattr(scenario, "validate_scenario", whole)
    monkeypatch.setattr(resolve, "validate_scenario", whole)
    monkeypatch.setattr(scenario_analysis, "validate_gain_design", gain_design)
    return calls


@pytest.mark.parametrize("command", ["analyze", "design"])
def test_analyze_and_design_validate_the_scenario_once(command, tmp_path, monkeypatch):
    calls = _count_validations(monkeypatch)
    code, _, err = _run(command, COMPLIANCE, "--scenario", "guided_spring_admittance_designed",
                        "--out", tmp_path)
    assert code == EXIT_OK, err
    # The scenario has its gain design: nothing is added, nothing checked twice.
    assert calls == {"scenario": 1, "gain_design": 0}


def test_design_checks_the_gain_design_it_adds_once(tmp_path, monkeypatch):
    """A scenario without a gain design: `design` adds one and checks its rules alone
    (here: free motion has no stiffness to design against)."""
    calls = _count_validations(monkeypatch)
    code, _, err = _run("design", FREE, "--scenario", "free_motion_tracking", "--out", tmp_path)
    assert code == EXIT_BAD_INPUT and FREE_MOTION in err, (code, err)
    assert "gain_design.stiffness_estimate_N_per_m" in err
    assert calls == {"scenario": 1, "gain_design": 1}


# --------------------------------------------------------------------------
# One hop for the FMU path (issue 18 item 3): a command finds the scenario's FMU once,
# and validation's archive check, its coupling verdict and resolution read that.

FMU_SCENARIO = ROOT / "scenarios" / "fig5_designed_fmu.yaml"


def _count_fmu_path_resolutions(monkeypatch):
    """The arguments of every ``paths.resolve_fmu_path`` call, through every module
    that imported the function (and the ones that import it later, from ``paths``)."""
    import sys
    from hybrid_systems import paths
    original = paths.resolve_fmu_path
    calls = []

    def counted(*args, **kwargs):
        calls.append(args[0] if args else kwargs.get("fmu_path"))
        return original(*args, **kwargs)

    for name, module in list(sys.modules.items()):
        if name.startswith("hybrid_systems") and \
                getattr(module, "resolve_fmu_path", None) is original:
            monkeypatch.setattr(module, "resolve_fmu_path", counted)
    return calls


@pytest.mark.parametrize("command", ["validate", "run", "design", "analyze"])
def test_every_command_resolves_the_fmu_path_once(command, tmp_path, monkeypatch, built_fmus):
    calls = _count_fmu_path_resolutions(monkeypatch)
    extra = {"validate": [], "run": ["--out", tmp_path, "--scenario_text", "{duration_s: 0.1}"],
             "design": ["--out", tmp_path], "analyze": ["--out", tmp_path]}[command]
    code, _, err = _run(command, FMU_SCENARIO, "--scenario", "fig5_designed_fmu", *extra)
    assert code == EXIT_OK, err
    assert calls == ["fmus/GuidedSpring_fmi2.fmu"]


def test_the_located_fmu_path_follows_the_config(monkeypatch, tmp_path, built_fmus):
    """Kept per config object and per (fmu_path, folder): a changed path is found again,
    a path that names nothing is an error every time, with its field path."""
    from hybrid_systems.parts.environments.fmu_environment import located_fmu_path
    from hybrid_systems.paths import FmuPathError
    from hybrid_systems.scenario import load_scenario
    from hybrid_systems.validation import validate_scenario

    env = load_scenario(FMU_SCENARIO, "fig5_designed_fmu")[0].environment
    calls = _count_fmu_path_resolutions(monkeypatch)
    first = located_fmu_path(env, ROOT)
    assert located_fmu_path(env, ROOT) == first and first.is_absolute() and first.is_file()
    assert len(calls) == 1
    env.fmu_path = "fmus/GuidedSpring_fmi3.fmu"
    assert located_fmu_path(env, ROOT).name == "GuidedSpring_fmi3.fmu"
    assert len(calls) == 2
    env.fmu_path = str(tmp_path / "missing.fmu")
    for _ in range(2):
        with pytest.raises(FmuPathError):
            located_fmu_path(env, ROOT)
    assert len(calls) == 4
    scenario = load_scenario(FMU_SCENARIO, "fig5_designed_fmu")[0]
    scenario.environment.fmu_path = str(tmp_path / "missing.fmu")
    problems = validate_scenario(scenario, scenario_dir=ROOT)
    assert [p.path for p in problems] == ["environment.fmu_path"]
    assert "missing.fmu" in problems[0].message


def test_a_sweep_finds_each_points_fmu_once(tmp_path, monkeypatch, built_fmus):
    """A sweep point is validated on loading and hashed with its FMU's digest: the
    digest reads the file validation found (one resolution per point, and the base's)."""
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    spec = tmp_path / "count.yaml"
    spec.write_text(
        "count:\n"
        "  description: FMU path resolutions per point\n"
        f"  base: {{file: {FMU_SCENARIO}, scenario: fig5_designed_fmu}}\n"
        "  factors:\n"
        "  - path: duration_s\n"
        "    values: [0.1, 0.2, 0.3]\n")
    calls = _count_fmu_path_resolutions(monkeypatch)
    resolved = resolve_sweep(load_sweep(spec, "count"))
    assert len(resolved.points) == 3
    assert calls == ["fmus/GuidedSpring_fmi2.fmu"] * 4
    hashes = {resolved.points[i].content_hash for i in range(3)}
    assert len(hashes) == 3
