"""The Drake-free FMI layer: parameters from the model description, series stiffness,
and the validation of an FmuEnvironment config without running the FMU."""

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_systems.config import FmuEnvironment as FmuConfig
from hybrid_systems.config import FmuParameter, GuidedSpring, Wall
from hybrid_systems.environments import fmi_instance
from hybrid_systems.environments.fmi_description import (
    FmuDescription, FmuError, FmuLoadError, FmuParameterInfo, FmuUnitError, FmuVariableError,
    check_fmu_environment, default_stiffness_parameters, fmu_parameters, fmu_stiffness,
)
from hybrid_systems.errors import ConfigError
from hybrid_systems.fmu_build import fmu_path

from rigs import edited_fmu_copy

REPO = Path(__file__).resolve().parents[1]


pytestmark = pytest.mark.usefixtures("built_fmus")


def _vendor_wall(tmp_path, version=2):
    """The wall FMU as a vendor might ship it: the stiffness renamed ``k_wall`` and given
    in N/mm (defined as kg s^-2 with factor 1000), the start value rescaled to match."""
    def edit(xml):
        xml = xml.replace('name="stiffness"', 'name="k_wall"')
        start = Wall().contact_stiffness_N_per_m
        xml = re.sub(r'(name="k_wall".*?)unit="N/m"(.*?)start="[^"]+"',
                     lambda m: f'{m[1]}unit="N/mm"{m[2]}start="{start / 1000.0!r}"', xml,
                     count=1, flags=re.S)
        return xml.replace("<UnitDefinitions>", '<UnitDefinitions>\n    <Unit name="N/mm">'
                           '<BaseUnit kg="1" s="-2" factor="1000"/></Unit>')
    return edited_fmu_copy(tmp_path / f"VendorWall_fmi{version}.fmu",
                        fmu_path("SpringDamperWall", version), edit)


@pytest.mark.parametrize("module, names", [
    ("fmi_instance", "m.FmuInstance"),
    ("fmi_description", "m.FmuDescription and m.check_fmu_environment and "
                        "'hybrid_systems.environments.fmi_instance' not in sys.modules"),
], ids=["fmi_instance", "fmi_description"])
def test_the_module_does_not_import_pydrake(module, names):
    code = (f"import sys, hybrid_systems.environments.{module} as m; "
            f"assert {names}; "
            "print('pydrake' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("version", (2, 3))
def test_fmu_parameters_reads_the_model_description(version):
    params = fmu_parameters(fmu_path("GuidedSpring", version))
    assert list(params)[:3] == ["plate_mass", "spring_stiffness", "guide_damping"]
    assert params["spring_stiffness"] == FmuParameterInfo(
        name="spring_stiffness", start=GuidedSpring().stiffness_N_per_m, unit="N/m",
        causality="parameter", variability="tunable",
        description="Stiffness of the return spring", type="Real" if version == 2 else "Float64")
    assert params["plate_mass"].variability == "fixed"
    assert "tool_position" not in params and "contact_force" not in params
    assert "fail_at_time" not in params  # the shipped build has no test hooks


def test_fmu_parameters_of_a_broken_file(tmp_path):
    with pytest.raises(FmuLoadError, match="file not found"):
        fmu_parameters(tmp_path / "none.fmu")
    (tmp_path / "x.fmu").write_text("no zip")
    with pytest.raises(FmuLoadError, match="not a zip"):
        fmu_parameters(tmp_path / "x.fmu")


@pytest.mark.parametrize("version", (2, 3))
def test_guided_spring_stiffness_is_spring_and_contact_in_series(version):
    path = fmu_path("GuidedSpring", version)
    names = default_stiffness_parameters(path)
    assert names == ("spring_stiffness", "contact_stiffness")
    k, kc = GuidedSpring().stiffness_N_per_m, GuidedSpring().contact_stiffness_N_per_m
    assert fmu_stiffness(path, names) == k * kc / (k + kc)  # bit for bit the hand formula
    assert fmu_stiffness(path, names[::-1]) == pytest.approx(k * kc / (k + kc), rel=1e-15)
    assert fmu_stiffness(path, ["spring_stiffness"] * 3) == pytest.approx(k / 3, rel=1e-15)
    assert fmu_stiffness(path, names, {"spring_stiffness": 2000.0, "other": 5.0}) == \
        pytest.approx(2000.0 * kc / (2000.0 + kc), rel=1e-15)
    assert fmu_stiffness(path, ["spring_stiffness"]) == k
    assert fmu_stiffness(path, names, {"contact_stiffness": 0.0}) == 0.0
    assert fmu_stiffness(path, names, {"contact_stiffness": float("inf")}) == k


def test_stiffness_of_a_parameter_with_a_name_and_unit_of_its_own(tmp_path):
    path = fmu_path("SpringDamperWall", 3)
    assert default_stiffness_parameters(path) == ("stiffness",)
    assert fmu_stiffness(path, ["stiffness"]) == Wall().contact_stiffness_N_per_m
    vendor = _vendor_wall(tmp_path)
    assert default_stiffness_parameters(vendor) is None  # not one of ours
    assert fmu_parameters(vendor)["k_wall"].unit == "N/mm"
    # N/mm through the model description's unit definition: factor 1000
    assert fmu_stiffness(vendor, ["k_wall"]) == pytest.approx(Wall().contact_stiffness_N_per_m)
    assert fmu_stiffness(vendor, ["k_wall"], {"k_wall": 2.5}) == pytest.approx(2500.0)
    with pytest.raises(FmuVariableError, match=r"'stiffness' is not a parameter of the FMU; its "
                                               r"parameters are \['k_wall', 'damping', "
                                               r"'wall_position'\]") as info:
        fmu_stiffness(vendor, ["stiffness"])
    assert info.value.variable == "stiffness"
    assert isinstance(info.value, FmuError) and isinstance(info.value, RuntimeError)


def test_stiffness_errors(tmp_path):
    path = fmu_path("GuidedSpring", 2)
    with pytest.raises(FmuUnitError, match=r"'travel' has unit 'm'.*kg s\^-2"):
        fmu_stiffness(path, ["travel"])
    with pytest.raises(ConfigError, match="at least one"):
        fmu_stiffness(path, [])
    with pytest.raises(ConfigError, match="at least one"):
        fmu_stiffness(path, "spring_stiffness")
    with pytest.raises(ConfigError, match=r"must be >= 0.*-1"):
        fmu_stiffness(path, ["spring_stiffness"], {"spring_stiffness": -1.0})


# --------------------------------------------------------------------------
# check_fmu_environment


def _config(version=2, **kwargs):
    return FmuConfig(fmu_path=str(fmu_path("GuidedSpring", version)), **kwargs)


@pytest.fixture
def no_instantiation(monkeypatch):
    """Validation must not instantiate: make every way to do it fail loudly."""
    def refuse(*args, **kwargs):
        raise AssertionError("check_fmu_environment instantiated the FMU")
    import fmpy.fmi2
    import fmpy.fmi3
    monkeypatch.setattr(fmpy.fmi2, "FMU2Slave", refuse)
    monkeypatch.setattr(fmpy.fmi3, "FMU3Slave", refuse)
    monkeypatch.setattr(fmi_instance.FmuInstance, "__init__", refuse)


@pytest.mark.parametrize("version", (2, 3))
def test_a_good_config_has_no_problems(version, no_instantiation):
    config = _config(version, parameters=[FmuParameter("spring_stiffness", 1000.0, "N/m"),
                                          FmuParameter("plate_mass", 0.1)])
    assert check_fmu_environment(config, scenario_dir=None) == []
    config.stiffness_parameters = ["spring_stiffness", "contact_stiffness"]
    assert check_fmu_environment(config, scenario_dir=None) == []


def test_the_shipped_scenarios_fmu_path_checks_out(no_instantiation):
    config = FmuConfig(fmu_path="fmus/GuidedSpring_fmi2.fmu")
    assert check_fmu_environment(config, REPO / "scenarios") == []


def test_every_problem_is_reported_with_its_field(no_instantiation):
    config = _config(3, position_input="tool_pos", velocity_input="travel",
                     force_output="tool_velocity",
                     parameters=[FmuParameter("spring_k", 1.0),
                                 FmuParameter("spring_stiffness", 1.0, "N/mm"),
                                 FmuParameter("contact_stiffness", 1e5, "N/m")])
    config.stiffness_parameters = ["spring_stiffness", "k_contact", "travel"]
    problems = dict(check_fmu_environment(config, None))
    assert set(problems) == {
        "environment.position_input", "environment.velocity_input",
        "environment.force_output", "environment.parameters[0].name",
        "environment.parameters[1].unit", "environment.stiffness_parameters[1]",
        "environment.stiffness_parameters[2]"}
    assert re.search(r"input variable 'tool_pos' unknown; the FMU's inputs are "
                     r"\['tool_position', 'tool_velocity'\]",
                     problems["environment.position_input"])
    assert "causality 'parameter'" in problems["environment.velocity_input"]
    assert "causality 'input'" in problems["environment.force_output"]
    assert "'spring_k' unknown; valid parameters: ['contact_damping'" in \
        problems["environment.parameters[0].name"]
    assert "given in 'N/mm' but declared in 'N/m'" in problems["environment.parameters[1].unit"]
    assert "'k_contact' is not a parameter" in problems["environment.stiffness_parameters[1]"]
    assert "'travel' has unit 'm'" in problems["environment.stiffness_parameters[2]"]


def test_an_empty_velocity_input_is_not_checked_and_stiffness_none_is_skipped(no_instantiation):
    config = _config(2, velocity_input="")
    assert getattr(config, "stiffness_parameters", None) is None
    assert check_fmu_environment(config, None) == []
    config.stiffness_parameters = []
    assert check_fmu_environment(config, None) == [
        ("environment.stiffness_parameters", "must list at least one parameter name (got [])")]


def test_file_problems_are_reported_on_fmu_path(tmp_path, no_instantiation):
    def only(config):
        problems = check_fmu_environment(config, tmp_path)
        assert [field for field, _ in problems] == ["environment.fmu_path"], problems
        return problems[0][1]

    assert "not found: 'missing.fmu'" in only(FmuConfig(fmu_path="missing.fmu"))
    assert str(tmp_path / "missing.fmu") in only(FmuConfig(fmu_path="missing.fmu"))
    (tmp_path / "folder.fmu").mkdir()
    assert "is a directory" in only(FmuConfig(fmu_path="folder.fmu"))
    (tmp_path / "text.fmu").write_text("hello")
    assert "not a zip" in only(FmuConfig(fmu_path="text.fmu"))
    source = fmu_path("GuidedSpring", 2)
    edited_fmu_copy(tmp_path / "nobin.fmu", source, drop_binaries=True)
    assert "no binary for this platform" in only(FmuConfig(fmu_path="nobin.fmu"))
    edited_fmu_copy(tmp_path / "me.fmu", source, lambda xml: re.sub(
        r"<CoSimulation.*?</CoSimulation>", '<ModelExchange modelIdentifier="GuidedSpring"/>',
        xml, flags=re.S))
    assert "no CoSimulation interface" in only(FmuConfig(fmu_path="me.fmu"))
    edited_fmu_copy(tmp_path / "v1.fmu", source, lambda xml: xml.replace('fmiVersion="2.0"',
                                                                      'fmiVersion="1.0"'))
    assert "FMI version '1.0' is not supported" in only(FmuConfig(fmu_path="v1.fmu"))
    edited_fmu_copy(tmp_path / "bad.fmu", source, lambda xml: xml[:200])
    assert "cannot read modelDescription.xml" in only(FmuConfig(fmu_path="bad.fmu"))


def test_a_vendor_fmu_with_its_own_names(tmp_path, no_instantiation):
    vendor = _vendor_wall(tmp_path, version=3)
    config = FmuConfig(fmu_path=vendor.name,
                       parameters=[FmuParameter("k_wall", 2.0, "N/mm")])
    config.stiffness_parameters = ["k_wall"]
    assert check_fmu_environment(config, tmp_path) == []
    config.parameters = [FmuParameter("k_wall", 2000.0, "N/m")]
    assert check_fmu_environment(config, tmp_path) == [
        ("environment.parameters[0].unit",
         f"FMU {vendor.name} (SpringDamperWall): 'k_wall' given in 'N/m' but declared in "
         "'N/mm'")]


def test_a_run_makes_the_same_checks(no_instantiation):
    """FmuDescription is what FmuInstance checks with; its errors are those of a run."""
    description = FmuDescription(fmu_path("GuidedSpring", 2))
    description.check_runnable()
    with pytest.raises(FmuVariableError, match=r"unknown parameter\(s\) \['a', 'b'\]"):
        description.check_parameters([FmuParameter("a", 1.0), FmuParameter("b", 1.0)])
    with pytest.raises(FmuUnitError, match="unit mismatch"):
        description.check_parameters([FmuParameter("travel", 1.0, "mm")])
    with pytest.raises(ConfigError, match=r"parameters\[0\].*expected an FmuParameter"):
        description.check_parameters([("travel", 1.0)])
    assert description.check_parameters([FmuParameter("travel", 0.02, "m")])[0][1] == 0.02
    assert dataclasses.is_dataclass(FmuParameterInfo)
