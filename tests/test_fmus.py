"""Tests of the project's own environment FMUs (fmus/, hybrid_systems/fmu_build.py).

Run from the repository root:  python -m pytest tests/test_fmus.py
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

try:
    from hybrid_systems import fmu_build
except ImportError:  # not installed: fall back to the source tree
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hybrid_systems import fmu_build

from hybrid_systems.config import GuidedSpring as GuidedSpringConfig
from hybrid_systems.config import Wall as WallConfig
from hybrid_systems.errors import HybridSystemsError
from hybrid_systems.fmu_build import FmuBuildError, build_fmu, build_fmus, fmu_path

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from rigs import edited_fmu_copy  # noqa: E402

HOST_DIR = Path(__file__).resolve().parent / "fmu_host"
ALL = [(m, v) for m in ("GuidedSpring", "SpringDamperWall") for v in (2, 3)]
IDS = [f"{m}-fmi{v}" for m, v in ALL]
ERROR = 3  # fmi2Error == fmi3Error

# Defaults: those the native environments share come from config's default instances
# (test_shared_defaults_come_from_the_config_dataclasses); all must match the
# modelDescription (test_defaults_match_xml).
_gs, _wall = GuidedSpringConfig(), WallConfig()
GS = dict(plate_mass=_gs.plate_mass_kg, spring_stiffness=_gs.stiffness_N_per_m,
          guide_damping=_gs.guide_damping_N_s_per_m, travel=_gs.travel_m,
          end_stop_stiffness=1e6, end_stop_damping=50.0,
          contact_stiffness=_gs.contact_stiffness_N_per_m,
          contact_damping=_gs.contact_damping_N_s_per_m)
WALL = dict(stiffness=_wall.contact_stiffness_N_per_m, damping=_wall.contact_damping_N_s_per_m,
            wall_position=0.0)


def static_force(model: str, x: float, p: dict | None = None) -> float:
    """Analytic steady-state contact force for a constant tool position x > 0 (in contact)."""
    if model == "GuidedSpring":
        q = {**GS, **(p or {})}
        k, kc, ks, travel = q["spring_stiffness"], q["contact_stiffness"], q["end_stop_stiffness"], q["travel"]
        # spring k and contact kc in series: kc*(x - s) = k*s
        s = kc * x / (k + kc)
        if s > travel:  # plate rests on the end stop: kc*(x - s) = k*s + ks*(s - travel)
            s = (kc * x + ks * travel) / (k + kc + ks)
        return kc * (x - s)
    q = {**WALL, **(p or {})}
    return q["stiffness"] * max(0.0, x - q["wall_position"])


pytestmark = pytest.mark.usefixtures("built_fmus")


@pytest.fixture(scope="session")
def hooked(tmp_path_factory):
    """The test builds (-DHS_TEST_HOOKS: fail_at_time, abort_at_time), by (model, version)."""
    out = tmp_path_factory.mktemp("test_hooks")
    built = build_fmus(out_dir=out, test_hooks=True)
    return {(m, v): out / f"{m}_fmi{v}.fmu" for m, v in ALL if out / f"{m}_fmi{v}.fmu" in built}


class Sim:
    """Uniform driver for FMU2Slave / FMU3Slave that records the FMU's log messages."""

    def __init__(self, model: str, version: int, path: Path | None = None):
        path = Path(path) if path is not None else fmu_path(model, version)
        self.model, self.version = model, version
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        kw = dict(guid=self.md.guid, unzipDirectory=self.dir,
                  modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="test")
        if version == 2:
            self.fmu = FMU2Slave(**kw)
            self._cb = fmi2CallbackFunctions()
            self._cb.logger = fmi2CallbackLoggerTYPE(self._log2)
            self._cb.allocateMemory = defaultCallbacks.allocateMemory
            self._cb.freeMemory = defaultCallbacks.freeMemory
            self.fmu.instantiate(callbacks=self._cb)
        else:
            self.fmu = FMU3Slave(**kw)
            self.fmu.instantiate(logMessage=self._log3)
        self.t = 0.0

    def _log2(self, env, name, status, category, message):
        self.messages.append((status, message.decode()))

    def _log3(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def enter_init(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def init(self, **values):
        self.enter_init()
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.t = 0.0
        return self

    def set(self, **values):
        if values:
            vrs = [self.vr[k] for k in values]
            f = self.fmu.setReal if self.version == 2 else self.fmu.setFloat64
            f(vrs, list(values.values()))

    def get(self, *names):
        f = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
        return f([self.vr[n] for n in names])

    def step(self, h=1e-3):
        self.fmu.doStep(self.t, h)
        self.t += h

    def run(self, n, h=1e-3, profile=None, names=("contact_force",)):
        out = []
        for i in range(n):
            if profile is not None:
                x, v = profile(self.t)
                self.set(tool_position=x, tool_velocity=v)
            self.step(h)
            out.append(self.get(*names))
        return np.array(out)

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == 2 else self.fmu.getFMUState()

    def set_state(self, s):
        return self.fmu.setFMUstate(s) if self.version == 2 else self.fmu.setFMUState(s)

    def free_state(self, s):
        return self.fmu.freeFMUstate(s) if self.version == 2 else self.fmu.freeFMUState(s)

    def serialize(self, s) -> bytes:
        return self.fmu.serializeFMUstate(s) if self.version == 2 else self.fmu.serializeFMUState(s)

    def deserialize(self, data: bytes):
        return self.fmu.deSerializeFMUstate(data) if self.version == 2 else self.fmu.deserializeFMUState(data)

    def errors(self):
        return [m for s, m in self.messages if s >= ERROR]

    def close(self):
        try:
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def sim_factory():
    sims = []

    def make(model, version, path=None):
        s = Sim(model, version, path)
        sims.append(s)
        return s

    yield make
    for s in sims:
        s.close()


def wiggle(t):
    """Tool moving in and out of contact: position (m) and velocity (m/s)."""
    w = 2 * math.pi * 5.0
    return 0.004 + 0.01 * math.sin(w * t), 0.01 * w * math.cos(w * t)


def call_fails(fn, *args, **kwargs) -> int:
    with pytest.raises(FMICallException) as info:
        fn(*args, **kwargs)
    return info.value.status


# ---------------------------------------------------------------------------
# archive, model description
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_fmpy_validation_has_no_problems(model, version):
    assert validate_fmu(str(fmu_path(model, version))) == []


def _fmutool_problems(path: Path) -> tuple[int, list[str]]:
    """Exit code (the number of errors) and ERROR / WARNING lines of `fmutool -input <path> -check`."""
    exe = shutil.which("fmutool")
    if exe is None:
        pytest.skip("fmutool (package fmu-manipulation-toolbox) is not installed")
    proc = subprocess.run([exe, "-input", str(path), "-check"], capture_output=True, text=True,
                          timeout=120)
    text = proc.stdout + proc.stderr
    assert "Generic Conformity Checks" in text, text  # it did check
    return proc.returncode, [line for line in text.splitlines() if line.startswith(("ERROR", "WARNING"))]


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_fmutool_check_has_no_problems(model, version):
    assert _fmutool_problems(fmu_path(model, version)) == (0, [])


def test_fmutool_check_finds_a_broken_model_description(tmp_path):
    """The second checker can fail: outputs declared initial="exact" without a start value."""
    source = fmu_path("GuidedSpring", 2)
    broken = tmp_path / "broken.fmu"
    edited_fmu_copy(broken, source,
                    lambda xml: xml.replace('initial="calculated"', 'initial="exact"'))
    status, problems = _fmutool_problems(broken)
    assert status > 0
    assert any("contact_force" in line and "start value" in line for line in problems), problems


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_archive_layout_and_model_description(model, version):
    path = fmu_path(model, version)
    names = set(zipfile.ZipFile(path).namelist())
    plat = "linux64" if version == 2 else "x86_64-linux"
    assert f"binaries/{plat}/{model}.so" in names
    assert "modelDescription.xml" in names
    md = read_model_description(str(path))
    cs = md.coSimulation
    assert cs.modelIdentifier == model
    # every source the build description names is in the archive
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert files and all(f"sources/{f}" in names for f in files)
    if version == 3:
        assert "sources/buildDescription.xml" in names
    # capability flags, read from the XML itself (attribute names differ between versions)
    from xml.etree import ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    flags = root.find("CoSimulation").attrib
    state = "FMUstate" if version == 2 else "FMUState"
    expected = {
        "canHandleVariableCommunicationStepSize": "true",
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        f"canGetAndSet{state}": "true",
        f"canSerialize{state}": "true",
        ("providesDirectionalDerivative" if version == 2 else "providesDirectionalDerivatives"): "false",
    }
    assert {k: flags.get(k) for k in expected} == expected
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert float(md.defaultExperiment.stepSize) == 0.001
    # units: every real variable has a unit defined with base unit exponents
    units = {u.name: u for u in md.unitDefinitions}
    assert units["N"].baseUnit.kg == 1 and units["N"].baseUnit.m == 1 and units["N"].baseUnit.s == -2
    assert units["N/m"].baseUnit.kg == 1 and units["N/m"].baseUnit.s == -2
    for v in md.modelVariables:
        assert v.unit in units, v.name
    # model structure: all outputs listed; they depend on the tool inputs
    outputs = {u.variable.name: u for u in md.outputs}
    assert set(outputs) == {v.name for v in md.modelVariables if v.causality == "output"}
    deps = {n: {d.name for d in u.dependencies} for n, u in outputs.items()}
    assert deps["contact_force"] == {"tool_position", "tool_velocity"}
    if model == "GuidedSpring":
        assert all(d == {"tool_position", "tool_velocity"} for d in deps.values())
    init = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(init) == set(outputs)
    assert {"tool_position", "tool_velocity"} <= init["contact_force"]


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_shared_defaults_come_from_the_config_dataclasses(model, version):
    md = read_model_description(str(fmu_path(model, version)))
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    expected = GS if model == "GuidedSpring" else WALL
    assert {k: starts[k] for k in expected} == expected
    if model == "GuidedSpring":  # the native plate's defaults, not the FMU's old 0.05 kg, 50 N s/m
        assert starts["plate_mass"] == GuidedSpringConfig().plate_mass_kg
        assert starts["contact_damping"] == GuidedSpringConfig().contact_damping_N_s_per_m
    else:
        assert starts["stiffness"] == WallConfig().contact_stiffness_N_per_m


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_shipped_fmus_have_no_test_hooks_and_test_builds_do(model, version, hooked):
    shipped = {v.name for v in read_model_description(str(fmu_path(model, version))).modelVariables}
    assert not shipped & {"fail_at_time", "abort_at_time"}
    test_build = read_model_description(str(hooked[(model, version)]))
    hooks = {v.name: v for v in test_build.modelVariables if v.name in fmu_build.TEST_HOOK_PARAMETERS}
    assert set(hooks) == {"fail_at_time", "abort_at_time"}
    assert all(v.causality == "parameter" and v.variability == "tunable" and float(v.start) == -1.0
               and v.unit == "s" for v in hooks.values())
    # every other variable is the same, with the same value reference
    same = {(v.name, v.valueReference) for v in test_build.modelVariables if v.name not in hooks}
    assert same == {(v.name, v.valueReference)
                    for v in read_model_description(str(fmu_path(model, version))).modelVariables}
    assert test_build.guid != read_model_description(str(fmu_path(model, version))).guid
    # the shipped binary does not even contain the hook's message
    with zipfile.ZipFile(fmu_path(model, version)) as zf:
        binary = zf.read(f"binaries/{'linux64' if version == 2 else 'x86_64-linux'}/{model}.so")
    assert b"fail_at_time" not in binary and b"abort_at_time" not in binary


def test_hook_variant_sources_refuse_the_wrong_build_flag(tmp_path):
    """A generated header pins its variant: compiling with the wrong flag is an #error."""
    for hooks in (False, True):
        stage = fmu_build.stage_fmu("SpringDamperWall", 2, tmp_path / f"s{hooks}", test_hooks=hooks)
        src = stage / "sources"
        cmd = ["gcc", "-std=c99", "-fsyntax-only", f"-I{src}", f"-I{fmu_build.fmi_include_dir()}",
               *([] if hooks else ["-DHS_TEST_HOOKS"]), str(src / "spring_damper_wall.c")]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode != 0 and "-DHS_TEST_HOOKS" in proc.stderr, proc.stderr


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_defaults_match_xml(model, version, sim_factory):
    """The generated C table and the XML agree on every start value."""
    sim = sim_factory(model, version)
    sim.enter_init()
    for v in sim.md.modelVariables:
        if v.causality in ("parameter", "input"):
            assert sim.get(v.name)[0] == float(v.start), v.name


# ---------------------------------------------------------------------------
# C host (dlopen)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="session")
def hosts(tmp_path_factory):
    out = tmp_path_factory.mktemp("hosts")
    exe = {}
    for v in (2, 3):
        exe[v] = out / f"host{v}"
        cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{fmu_build.fmi_include_dir()}",
               str(HOST_DIR / f"host{v}.c"), "-o", str(exe[v]), "-ldl"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
    return exe


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_c_host_static_force_and_state(model, version, hosts, tmp_path):
    path = fmu_path(model, version)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmp_path)
    plat = "linux64" if version == 2 else "x86_64-linux"
    binary = tmp_path / "binaries" / plat / f"{model}.so"
    x = 0.01
    expected = static_force(model, x)
    assert expected > 1.0
    proc = subprocess.run(
        [str(hosts[version]), str(binary), md.guid, str(vr["tool_position"]), str(vr["contact_force"]),
         repr(x), repr(expected), "0.01"],
        capture_output=True, text=True, timeout=30,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "OK" in proc.stdout
    # the wrong-state doStep made the FMU log an error message
    assert "not allowed" in proc.stderr


# ---------------------------------------------------------------------------
# behaviour in fmpy
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize(
    "x,params",
    [
        (0.01, {}),
        (0.02, {"spring_stiffness": 2500.0, "contact_stiffness": 4e4, "contact_damping": 30.0}),
        (0.08, {}),  # plate pushed onto the end stop at s = travel
    ],
    ids=["default", "tuned", "end-stop"],
)
def test_guided_spring_static_force(version, x, params, sim_factory):
    sim = sim_factory("GuidedSpring", version).init(tool_position=x, **params)
    sim.run(1000)
    f, s, v, comp = sim.get("contact_force", "plate_position", "plate_velocity", "compression")
    expected = static_force("GuidedSpring", x, params)
    assert f == pytest.approx(expected, rel=0.01)
    q = {**GS, **params}
    assert s == pytest.approx(x - expected / q["contact_stiffness"], rel=0.01)
    assert comp == s
    assert abs(v) < 1e-3
    if x > GS["travel"]:
        # on the stop: s = (kc*x + ks*travel) / (k + kc + ks), beyond travel
        assert s > GS["travel"]
        kc, ks, k = GS["contact_stiffness"], GS["end_stop_stiffness"], GS["spring_stiffness"]
        assert s == pytest.approx((kc * x + ks * GS["travel"]) / (k + kc + ks), rel=0.01)


@pytest.mark.parametrize("version", (2, 3))
def test_wall_force_law(version, sim_factory):
    sim = sim_factory("SpringDamperWall", version).init(wall_position=0.002, stiffness=1e4, damping=20.0)
    cases = [
        (0.012, 0.0, 1e4 * 0.01, 0.01),
        (0.012, 0.1, 1e4 * 0.01 + 20 * 0.1, 0.01),
        (0.003, -1.0, 0.0, 0.001),  # 10 N - 20 N < 0: clamped, no adhesion
        (0.001, 0.5, 0.0, 0.0),  # not touching
    ]
    previous = 0.0  # value computed at initialization from the default inputs
    for x, v, f, d in cases:
        sim.set(tool_position=x, tool_velocity=v)
        # outputs change only in doStep: they still show the previous inputs
        assert sim.get("contact_force")[0] == previous
        sim.step()
        assert sim.get("contact_force")[0] == pytest.approx(f, abs=1e-12)
        assert sim.get("penetration")[0] == pytest.approx(d, abs=1e-15)
        previous = sim.get("contact_force")[0]


@pytest.mark.parametrize("version", (2, 3))
def test_guided_spring_no_adhesion_and_extrapolation(version, sim_factory):
    sim = sim_factory("GuidedSpring", version).init()
    # tool away from the plate: no force, plate stays at rest
    sim.set(tool_position=-0.005, tool_velocity=0.0)
    sim.run(10)
    assert sim.get("contact_force", "plate_position") == [0.0, 0.0]
    # tool at -1 mm moving at 2 m/s: it reaches the plate within the 1 ms step
    # only through the documented linear extrapolation
    x0, v, h = -0.001, 2.0, 1e-3
    sim.set(tool_position=x0, tool_velocity=v)
    sim.step(h)
    f, s, sd = sim.get("contact_force", "plate_position", "plate_velocity")
    assert f > 0.0 and s > 0.0
    # the reported force is the contact law at the end of the step
    assert f == pytest.approx(GS["contact_stiffness"] * (x0 + v * h - s) + GS["contact_damping"] * (v - sd), rel=1e-12)
    # retracting fast: the contact never pulls
    sim.set(tool_position=s, tool_velocity=-5.0)
    sim.step(h)
    assert sim.get("contact_force")[0] == 0.0


@pytest.mark.parametrize("version", (2, 3))
def test_guided_spring_variable_step_size(version, sim_factory):
    """Communication steps that are multiples of internal_step give the same
    trajectory; a non-multiple (shortened last sub-step) stays close."""
    ref = sim_factory("GuidedSpring", version).init(tool_position=0.01)
    ref.run(100, h=1e-3)
    a = ref.get("contact_force", "plate_position")
    fine = sim_factory("GuidedSpring", version).init(tool_position=0.01)
    fine.run(400, h=2.5e-4)  # 2.5 internal steps: 3 sub-steps, the last one shortened
    b = fine.get("contact_force", "plate_position")
    mult = sim_factory("GuidedSpring", version).init(tool_position=0.01)
    for h in [5e-4, 1e-3, 2e-4, 3e-4] * 50:
        mult.step(h)
    c = mult.get("contact_force", "plate_position")
    assert mult.t == pytest.approx(0.1)
    assert c == pytest.approx(a, rel=1e-9)
    assert b == pytest.approx(a, rel=0.01)


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_state_round_trip_gives_identical_trajectories(model, version, sim_factory):
    sim = sim_factory(model, version).init()
    sim.run(137, profile=wiggle)
    state = sim.get_state()
    t0 = sim.t
    names = ("contact_force", "plate_position") if model == "GuidedSpring" else ("contact_force", "penetration")
    first = sim.run(200, profile=wiggle, names=names)
    assert np.ptp(first[:, 0]) > 1.0  # the trajectory is not trivial
    sim.set_state(state)
    sim.t = t0
    second = sim.run(200, profile=wiggle, names=names)
    assert np.array_equal(first, second)
    sim.free_state(state)


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_serialization_round_trip(model, version, sim_factory):
    sim = sim_factory(model, version).init()
    sim.run(137, profile=wiggle)
    t0 = sim.t
    state = sim.get_state()
    data = sim.serialize(state)
    sim.free_state(state)
    assert isinstance(data, bytes) and len(data) > 64
    first = sim.run(200, profile=wiggle)
    # restore into a fresh instance of the same FMU
    other = sim_factory(model, version).init()
    restored = other.deserialize(data)
    other.set_state(restored)
    other.t = t0
    second = other.run(200, profile=wiggle)
    assert np.array_equal(first, second)
    other.free_state(restored)
    # a corrupted or truncated image is rejected
    bad = bytearray(data)
    bad[0] ^= 0xFF
    assert call_fails(other.deserialize, bytes(bad)) == ERROR
    assert call_fails(other.deserialize, data[:-8]) == ERROR
    assert other.errors()


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_fail_at_time_hook(model, version, sim_factory, hooked):
    sim = sim_factory(model, version, hooked[(model, version)]).init(tool_position=0.005,
                                                                   fail_at_time=0.01)
    sim.run(5)
    saved = sim.get_state()
    sim.run(4)  # up to t = 0.009
    assert sim.t == pytest.approx(0.009)
    assert call_fails(sim.fmu.doStep, sim.t, 1e-3) == ERROR
    assert any("fail_at_time" in m for m in sim.errors())
    # in the error state further steps are refused ...
    assert call_fails(sim.fmu.doStep, sim.t, 1e-3) == ERROR
    # ... but a saved state can be restored, the hook disabled, and the run continued
    sim.set_state(saved)
    sim.t = 0.005
    sim.set(fail_at_time=-1.0)
    sim.run(20)
    assert sim.t == pytest.approx(0.025)
    sim.free_state(saved)
    # reset returns to the instantiated state with default parameters
    sim.fmu.reset()
    sim.init(tool_position=0.005)
    assert sim.get("fail_at_time")[0] == -1.0
    assert sim.run(20).max() > 0.0  # in contact (the light plate may bounce off at times)


_ABORT_SCRIPT = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05, step_size=1e-3, fmi_type="CoSimulation",
             start_values={"abort_at_time": float(sys.argv[2])})
print("finished")
"""


@pytest.mark.parametrize("model,version", [ALL[0], ALL[3]], ids=[IDS[0], IDS[3]])
def test_abort_at_time_hook_kills_the_process(model, version, hooked, tmp_path):
    path = hooked[(model, version)]
    killed = subprocess.run([sys.executable, "-c", _ABORT_SCRIPT, str(path), "0.02"],
                            capture_output=True, text=True, timeout=120)
    assert killed.returncode == -6, killed.stderr  # SIGABRT
    assert "finished" not in killed.stdout
    survived = subprocess.run([sys.executable, "-c", _ABORT_SCRIPT, str(path), "-1"],
                              capture_output=True, text=True, timeout=120)
    assert survived.returncode == 0 and "finished" in survived.stdout, survived.stderr


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
@pytest.mark.parametrize("name", ["tool_position", "tool_velocity"])
def test_nan_input_gives_error(model, version, name, sim_factory):
    sim = sim_factory(model, version).init(tool_position=0.005)
    sim.run(3)
    sim.set(**{name: float("nan")})
    assert call_fails(sim.fmu.doStep, sim.t, 1e-3) == ERROR
    assert any(name in m and "not finite" in m for m in sim.errors())
    sim.fmu.reset()  # allowed after an error
    sim.init(tool_position=0.005)
    sim.run(3)


@pytest.mark.parametrize("version", (2, 3))
def test_divergence_is_reported(version, sim_factory):
    # internal step far beyond the stability limit of the explicit contact force
    sim = sim_factory("GuidedSpring", version).init(internal_step=5e-3, tool_position=0.01)
    with pytest.raises(FMICallException) as info:
        sim.run(200)
    assert info.value.status == ERROR
    assert any("diverged" in m for m in sim.errors())


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_calls_in_wrong_state_are_rejected(model, version, sim_factory):
    sim = sim_factory(model, version)
    # getting or stepping before initialization
    assert call_fails(sim.get, "contact_force") == ERROR
    assert call_fails(sim.fmu.doStep, 0.0, 1e-3) == ERROR
    if model == "GuidedSpring":
        assert call_fails(sim.set, plate_mass=0.0) == ERROR  # must be > 0
    assert call_fails(sim.set, **{"spring_stiffness" if model == "GuidedSpring" else "stiffness":
                                  float("nan")}) == ERROR
    sim.init()
    assert call_fails(sim.fmu.exitInitializationMode) == ERROR
    assert call_fails(sim.set, contact_force=1.0) == ERROR  # outputs are not settable
    if model == "GuidedSpring":
        assert call_fails(sim.set, plate_mass=1.0) == ERROR  # fixed after initialization
        assert call_fails(sim.set, contact_stiffness=-1.0) == ERROR  # out of range
        sim.set(contact_stiffness=2e5)  # tunable
    else:
        assert call_fails(sim.set, stiffness=-1.0) == ERROR
        sim.set(stiffness=2e4)
    assert call_fails(sim.fmu.doStep, sim.t, 0.0) == ERROR  # step size must be > 0
    sim.fmu.reset()
    sim.init()
    sim.step()
    sim.fmu.terminate()
    assert call_fails(sim.fmu.doStep, sim.t, 1e-3) == ERROR
    assert call_fails(sim.fmu.terminate) == ERROR
    assert len(sim.errors()) >= 8
    assert all(m for m in sim.errors())


# ---------------------------------------------------------------------------
# building
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_rebuild_from_sources_with_fmpy(model, version, tmp_path, sim_factory):
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    src = fmu_path(model, version)
    unzip = tmp_path / "unzipped"
    with zipfile.ZipFile(src) as zf:
        zf.extractall(unzip)
    shutil.rmtree(unzip / "binaries")
    build_platform_binary(
        unzip.resolve(), build_dir=None, all_warnings=True,
        cmake_options={"CMAKE_COMPILE_WARNING_AS_ERROR:BOOL": "ON"},
    )
    plat = "linux64" if version == 2 else "x86_64-linux"
    assert (unzip / "binaries" / plat / f"{model}.so").is_file()
    rebuilt = tmp_path / f"{model}_rebuilt.fmu"
    create_zip_archive(rebuilt, unzip)
    assert validate_fmu(str(rebuilt)) == []
    a = sim_factory(model, version).init()
    b = sim_factory(model, version, rebuilt).init()
    ra = a.run(300, profile=wiggle)
    rb = b.run(300, profile=wiggle)
    assert np.ptp(ra) > 1.0
    np.testing.assert_allclose(rb, ra, rtol=1e-9, atol=1e-12)


def test_build_fmus_skips_up_to_date_and_force_rebuilds(tmp_path):
    paths = build_fmus(out_dir=tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"{m}_fmi{v}.fmu" for m in fmu_build.MODELS
                                                   for v in (2, 3))
    stamps = {p: p.stat().st_mtime_ns for p in paths}
    assert build_fmus(out_dir=tmp_path) == paths
    assert {p: p.stat().st_mtime_ns for p in paths} == stamps
    os.utime(paths[0], ns=(0, 0))  # an old file built from the same sources is up to date
    build_fmus(out_dir=tmp_path)
    assert paths[0].stat().st_mtime_ns == 0
    paths[1].write_bytes(b"not an FMU")  # unreadable -> stale
    shutil.copy(paths[3], paths[2])  # another model's FMU under this name -> stale
    build_fmus(out_dir=tmp_path)
    assert read_model_description(str(paths[1])).fmiVersion == "3.0"
    assert read_model_description(str(paths[2])).modelName == "SpringDamperWall"
    assert read_model_description(str(paths[2])).fmiVersion == "2.0"
    assert paths[3].stat().st_mtime_ns == stamps[paths[3]]
    build_fmus(out_dir=tmp_path, force=True)
    assert all(p.stat().st_mtime_ns >= stamps[p] for p in paths if p != paths[0])


def test_a_source_change_gives_a_new_cache_folder_and_token(tmp_path, monkeypatch):
    models = tmp_path / "models"
    shutil.copytree(fmu_build.MODELS_DIR, models)
    key, token = fmu_build.source_key(), fmu_build.model_token(fmu_build.MODELS["GuidedSpring"])
    monkeypatch.setattr(fmu_build, "MODELS_DIR", models)
    assert fmu_build.source_key() == key  # same content, same key
    with open(models / "guided_spring.c", "a") as fh:
        fh.write("\n/* an edit */\n")
    assert fmu_build.source_key() != key
    assert fmu_build.model_token(fmu_build.MODELS["GuidedSpring"]) != token
    assert fmu_build.default_out_dir().name == fmu_build.source_key()


def test_fmu_path_is_in_the_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRID_SIM_CACHE_DIR", str(tmp_path / "cache"))
    expected = tmp_path / "cache" / "fmus" / fmu_build.source_key() / "GuidedSpring_fmi3.fmu"
    assert fmu_path("GuidedSpring", 3) == expected
    assert not expected.exists()  # not built by asking
    monkeypatch.delenv("HYBRID_SIM_CACHE_DIR")
    import platformdirs
    assert fmu_path("GuidedSpring", 3).is_relative_to(platformdirs.user_cache_dir("hybrid-systems"))
    assert "site-packages" not in str(fmu_path("GuidedSpring", 3))
    with pytest.raises(KeyError):
        fmu_path("NoSuchModel", 2)
    with pytest.raises(ValueError):
        fmu_path("GuidedSpring", 1)


def test_build_error_names_model_and_shows_gcc_output(tmp_path, monkeypatch):
    models = tmp_path / "models"
    models.mkdir()
    for f in fmu_build.MODELS_DIR.iterdir():
        shutil.copy2(f, models / f.name)
    with open(models / "guided_spring.c", "a") as fh:
        fh.write("\nint this_is_not_c99 = ;\n")
    monkeypatch.setattr(fmu_build, "MODELS_DIR", models)
    with pytest.raises(FmuBuildError) as info:
        build_fmu("GuidedSpring", 2, out_dir=tmp_path / "out")
    err = info.value
    assert isinstance(err, RuntimeError) and isinstance(err, HybridSystemsError)
    assert err.model == "GuidedSpring" and "GuidedSpring" in str(err)
    assert "error" in err.stderr and "guided_spring.c" in err.stderr
    assert err.stderr.strip() in str(err)
    assert not (tmp_path / "out" / "GuidedSpring_fmi2.fmu").exists()


@pytest.mark.parametrize("model,version", ALL, ids=IDS)
def test_debug_logging_accepts_the_declared_categories_only(model, version, sim_factory):
    from hybrid_systems.fmu_build import LOG_CATEGORIES
    sim = sim_factory(model, version)
    declared = [c.name for c in sim.md.logCategories]
    assert declared == [name for name, _ in LOG_CATEGORIES]
    sim.fmu.setDebugLogging(True, declared)  # every declared category: OK
    assert sim.errors() == []
    assert call_fails(sim.fmu.setDebugLogging, True, ["logEverything"]) == ERROR
    assert any("unknown category 'logEverything'" in m for m in sim.errors())
