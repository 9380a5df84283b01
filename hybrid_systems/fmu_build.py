"""Build the project's own environment FMUs (C99, FMI 2.0 and FMI 3.0 Co-Simulation).

The variable metadata below is the single source of truth: it is written into
each ``modelDescription.xml`` and into a generated C header
(``<Model>_vars.h``) that the C sources include, so the XML and the binary
cannot disagree about value references, defaults or causalities.

Usage::

    python -m hybrid_systems.fmu_build          # build stale archives
    python -m hybrid_systems.fmu_build --force  # rebuild all four

Archives are written to ``<repo>/fmus/<Model>_fmi<2|3>.fmu``; see docs/fmus.md.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

__all__ = [
    "FmuBuildError",
    "MODELS",
    "FMI_VERSIONS",
    "build_fmus",
    "ensure_fmus",
    "fmu_path",
    "fmi_include_dir",
]

FMUS_DIR = Path(__file__).resolve().parents[1] / "fmus"
SRC_DIR = FMUS_DIR / "src"
COMMON_DIR = SRC_DIR / "common"
MODELS_DIR = SRC_DIR / "models"
BUILD_DIR = FMUS_DIR / "build"

FMI_VERSIONS = (2, 3)

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
# Keep internal symbols private (only the fmi2*/fmi3* functions are exported,
# they carry visibility("default") from the FMI headers) and refuse to link
# if anything outside libc would be needed at load time.
EXTRA_FLAGS = ["-fvisibility=hidden", "-Wl,-z,defs"]


class FmuBuildError(RuntimeError):
    """Raised when an FMU cannot be built; names the model and carries gcc's stderr."""

    def __init__(self, model: str, fmi_version: int, message: str, stderr: str = ""):
        self.model = model
        self.fmi_version = fmi_version
        self.stderr = stderr
        text = f"building {model} (FMI {fmi_version}.0) failed: {message}"
        if stderr:
            text += "\n--- compiler output ---\n" + stderr.rstrip()
        super().__init__(text)


# ---------------------------------------------------------------------------
# model metadata
# ---------------------------------------------------------------------------

# unit name -> SI base unit exponents
UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
}

_C_KIND = {
    ("parameter", "fixed"): "HS_KIND_FIXED_PARAMETER",
    ("parameter", "tunable"): "HS_KIND_TUNABLE_PARAMETER",
    ("input", "continuous"): "HS_KIND_INPUT",
    ("output", "continuous"): "HS_KIND_OUTPUT",
    ("local", "continuous"): "HS_KIND_LOCAL",
}


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    causality: str  # parameter | input | output | local
    variability: str  # fixed | tunable | continuous
    unit: str
    description: str
    start: float | None = None  # parameters and inputs
    min: float | None = None  # smallest legal value (parameters)
    min_open: bool = False  # value must be strictly greater than min
    # ModelStructure (outputs): value references of the knowns they depend on
    output_deps: tuple[int, ...] = ()
    initial_deps: tuple[int, ...] = ()


@dataclass(frozen=True)
class Model:
    name: str
    c_file: str
    description: str
    variables: tuple[Variable, ...]

    @property
    def token(self) -> str:
        """GUID / instantiationToken; changes whenever the interface changes."""
        text = self.name + "|" + "|".join(repr(v) for v in self.variables)
        return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "hybrid_systems:" + text)) + "}"

    def var(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)


def _guided_spring() -> Model:
    P, I, O = "parameter", "input", "output"
    tool_in = (11, 12)
    v = (
        Variable("plate_mass", 1, P, "fixed", "kg", "Mass of the guided plate (> 0)", 0.05, 0.0, True),
        Variable("spring_stiffness", 2, P, "tunable", "N/m", "Stiffness of the return spring", 1000.0, 0.0),
        Variable("guide_damping", 3, P, "tunable", "N.s/m", "Viscous damping of the guide", 0.5, 0.0),
        Variable("travel", 4, P, "fixed", "m", "Travel of the plate: 0 <= s <= travel (> 0)", 0.03, 0.0, True),
        Variable("end_stop_stiffness", 5, P, "fixed", "N/m", "Stiffness of the end stops at s = 0 and s = travel", 1.0e6, 0.0),
        Variable("end_stop_damping", 6, P, "fixed", "N.s/m", "Damping of the end stops (push only)", 50.0, 0.0),
        Variable("contact_stiffness", 7, P, "tunable", "N/m", "Penalty stiffness of the tool-plate contact", 1.0e5, 0.0),
        Variable("contact_damping", 8, P, "tunable", "N.s/m", "Penalty damping of the tool-plate contact", 50.0, 0.0),
        Variable("internal_step", 9, P, "fixed", "s", "Internal integration step (symplectic Euler, > 0)", 1.0e-4, 0.0, True),
        Variable("fail_at_time", 10, P, "tunable", "s",
                 "Test hook: doStep returns an error once the end of the step reaches this time (< 0: never)", -1.0),
        Variable("tool_position", 11, I, "continuous", "m",
                 "Tool tip position along s; 0 = tip at the rest surface of the plate, > 0 toward the plate", 0.0),
        Variable("tool_velocity", 12, I, "continuous", "m/s",
                 "Tool tip velocity along s; also extrapolates tool_position within a step", 0.0),
        Variable("contact_force", 13, O, "continuous", "N",
                 "Force of the tool on the plate along +s (>= 0), end of step",
                 output_deps=tool_in, initial_deps=(7, 8, 11, 12)),
        Variable("plate_position", 14, O, "continuous", "m", "Plate position s, end of step",
                 output_deps=tool_in, initial_deps=()),
        Variable("plate_velocity", 15, O, "continuous", "m/s", "Plate velocity ds/dt, end of step",
                 output_deps=tool_in, initial_deps=()),
        Variable("compression", 16, O, "continuous", "m", "Spring compression (= plate_position), end of step",
                 output_deps=tool_in, initial_deps=()),
    )
    return Model(
        "GuidedSpring",
        "guided_spring.c",
        "Guided spring-loaded plate touched by a tool through a penalty contact",
        v,
    )


def _spring_damper_wall() -> Model:
    P, I, O = "parameter", "input", "output"
    v = (
        Variable("stiffness", 1, P, "tunable", "N/m", "Penalty stiffness of the wall", 1.0e4, 0.0),
        Variable("damping", 2, P, "tunable", "N.s/m", "Penalty damping of the wall", 20.0, 0.0),
        Variable("wall_position", 3, P, "tunable", "m", "Wall surface position along the tool axis", 0.0),
        Variable("fail_at_time", 4, P, "tunable", "s",
                 "Test hook: doStep returns an error once the end of the step reaches this time (< 0: never)", -1.0),
        Variable("tool_position", 5, I, "continuous", "m", "Tool tip position along the axis, > 0 into the wall", 0.0),
        Variable("tool_velocity", 6, I, "continuous", "m/s", "Tool tip velocity along the axis", 0.0),
        Variable("contact_force", 7, O, "continuous", "N",
                 "Force the tool exerts on the wall along +axis (>= 0), from the inputs set before doStep",
                 output_deps=(5, 6), initial_deps=(1, 2, 3, 5, 6)),
        Variable("penetration", 8, O, "continuous", "m",
                 "max(0, tool_position - wall_position), from the inputs set before doStep",
                 output_deps=(5,), initial_deps=(3, 5)),
    )
    return Model("SpringDamperWall", "spring_damper_wall.c", "Static penalty wall (spring-damper contact)", v)


MODELS: dict[str, Model] = {m.name: m for m in (_guided_spring(), _spring_damper_wall())}

COMMON_SOURCES = ("fmu_core.c", "fmu_core.h", "model.h")
GLUE = {2: "fmi2_glue.c", 3: "fmi3_glue.c"}
BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}

LOG_CATEGORIES = (
    ("logStatusError", "Errors (always reported)"),
    ("logStatusWarning", "Warnings (always reported)"),
    ("logInfo", "Diagnostics, only with debug logging on"),
)


# ---------------------------------------------------------------------------
# paths
# ---------------------------------------------------------------------------


def _check(model: str, fmi_version: int) -> Model:
    if model not in MODELS:
        raise KeyError(f"unknown model {model!r}; known: {sorted(MODELS)}")
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be 2 or 3, not {fmi_version!r}")
    return MODELS[model]


def fmu_path(model: str, fmi_version: int) -> Path:
    """Path of the archive ``fmus/<model>_fmi<fmi_version>.fmu`` (not built here)."""
    _check(model, fmi_version)
    return FMUS_DIR / f"{model}_fmi{fmi_version}.fmu"


def fmi_include_dir() -> Path:
    """Folder with the standard FMI headers shipped in the fmpy wheel."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise FileNotFoundError(f"FMI headers not found in {path}")
    return path


def _source_files(model: Model, fmi_version: int) -> list[Path]:
    """Every input the archive is built from (for the staleness check)."""
    files = [COMMON_DIR / f for f in COMMON_SOURCES]
    files.append(COMMON_DIR / GLUE[fmi_version])
    files.append(MODELS_DIR / model.c_file)
    files.append(Path(__file__).resolve())  # metadata and XML writer
    return files


def _is_stale(model: Model, fmi_version: int, archive: Path) -> bool:
    if not archive.is_file():
        return True
    built = archive.stat().st_mtime
    return any(f.stat().st_mtime > built for f in _source_files(model, fmi_version))


# ---------------------------------------------------------------------------
# generated files
# ---------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return repr(float(x))


def _c_double(x: float) -> str:
    text = repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return text


def _vars_header(model: Model) -> str:
    n = max(v.vr for v in model.variables)
    if sorted(v.vr for v in model.variables) != list(range(1, n + 1)):
        raise ValueError(f"{model.name}: value references must be 1..N without gaps")
    by_vr = {v.vr: v for v in model.variables}
    lines = [
        f"/* {model.name}_vars.h - GENERATED by hybrid_systems/fmu_build.py, do not edit. */",
        f"#ifndef HS_{model.name.upper()}_VARS_H",
        f"#define HS_{model.name.upper()}_VARS_H",
        "",
        f'#define HS_GENERATED_TOKEN "{model.token}"',
        f"#define HS_GENERATED_NUM_VARS {n}u",
        "",
    ]
    for v in model.variables:
        lines.append(f"#define VR_{v.name} {v.vr}u")
    lines += ["", "#define HS_GENERATED_VAR_TABLE { \\", '    {"time", HS_KIND_LOCAL, 0.0, 0.0, 0}, \\']
    for vr in range(1, n + 1):
        v = by_vr[vr]
        kind = _C_KIND[(v.causality, v.variability)]
        start = _c_double(v.start if v.start is not None else 0.0)
        vmin = _c_double(v.min) if v.min is not None else "-1.0e308"
        lines.append(f'    {{"{v.name}", {kind}, {start}, {vmin}, {int(v.min_open)}}}, \\')
    lines += ["}", "", "#endif", ""]
    return "\n".join(lines)


def _indent(elem: ET.Element) -> None:
    ET.indent(elem, space="  ")


def _unit_definitions(parent: ET.Element, model: Model) -> None:
    used = sorted({v.unit for v in model.variables} | {"s"})
    units = ET.SubElement(parent, "UnitDefinitions")
    for name in used:
        u = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})


def _log_categories(parent: ET.Element) -> None:
    cats = ET.SubElement(parent, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=desc)


def _default_experiment(parent: ET.Element) -> None:
    ET.SubElement(parent, "DefaultExperiment", startTime="0.0", stopTime="1.0", stepSize="0.001")


def _c_sources(model: Model, fmi_version: int) -> list[str]:
    return ["fmu_core.c", GLUE[fmi_version], model.c_file]


def _variable_attributes(v):
    """The attributes a variable has in both FMI versions' modelDescription."""
    attrs = {
        "name": v.name,
        "valueReference": str(v.vr),
        "description": v.description,
        "causality": v.causality,
        "variability": v.variability,
    }
    if v.causality == "output":
        attrs["initial"] = "calculated"
    return attrs


def _value_attributes(v: Variable) -> dict:
    """unit, start and (closed) min of a Real / Float64 variable, the same in FMI 2 and 3."""
    attrs = {"unit": v.unit}
    if v.start is not None:
        attrs["start"] = _fmt(v.start)
    if v.min is not None and not v.min_open:
        attrs["min"] = _fmt(v.min)
    return attrs


def _root_attributes(model: Model, version: int) -> dict:
    """The fmiModelDescription attributes; the model's token is FMI 2's guid and FMI 3's
    instantiationToken."""
    attrs = {"fmiVersion": f"{version}.0", "modelName": model.name,
             "guid" if version == 2 else "instantiationToken": model.token,
             "description": model.description, "author": "hybrid_systems project",
             "version": "1.0", "generationTool": "hybrid_systems.fmu_build",
             "variableNamingConvention": "flat"}
    if version == 2:
        attrs["numberOfEventIndicators"] = "0"
    return attrs


def _model_description_fmi2(model: Model) -> str:
    root = ET.Element("fmiModelDescription", _root_attributes(model, 2))
    cs = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model.name,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        },
    )
    files = ET.SubElement(cs, "SourceFiles")
    for f in _c_sources(model, 2):
        ET.SubElement(files, "File", name=f)
    _unit_definitions(root, model)
    _log_categories(root)
    _default_experiment(root)
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(sorted(model.variables, key=lambda v: v.vr), start=1):
        index[v.vr] = i
        attrs = _variable_attributes(v)
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", _value_attributes(v))
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in sorted(model.variables, key=lambda v: v.vr) if v.causality == "output"]
    out_el = ET.SubElement(ms, "Outputs")
    for v in outputs:
        deps = [index[d] for d in v.output_deps]
        ET.SubElement(
            out_el,
            "Unknown",
            {
                "index": str(index[v.vr]),
                "dependencies": " ".join(map(str, deps)),
                "dependenciesKind": " ".join("dependent" for _ in deps),
            },
        )
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for v in outputs:
        deps = [index[d] for d in v.initial_deps]
        ET.SubElement(init_el, "Unknown", {"index": str(index[v.vr]), "dependencies": " ".join(map(str, deps))})
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _model_description_fmi3(model: Model) -> str:
    root = ET.Element("fmiModelDescription", _root_attributes(model, 3))
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model.name,
            "needsExecutionTool": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true",
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "providesPerElementDependencies": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "maxOutputDerivativeOrder": "0",
            "providesIntermediateUpdate": "false",
            "mightReturnEarlyFromDoStep": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "hasEventMode": "false",
            "providesEvaluateDiscreteStates": "false",
        },
    )
    _unit_definitions(root, model)
    _log_categories(root)
    _default_experiment(root)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(
        mv,
        "Float64",
        {
            "name": "time",
            "valueReference": "0",
            "description": "Simulation time",
            "causality": "independent",
            "variability": "continuous",
            "unit": "s",
        },
    )
    for v in sorted(model.variables, key=lambda v: v.vr):
        attrs = _variable_attributes(v)
        attrs.update(_value_attributes(v))
        ET.SubElement(mv, "Float64", attrs)
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in sorted(model.variables, key=lambda v: v.vr) if v.causality == "output"]
    for v in outputs:
        ET.SubElement(
            ms,
            "Output",
            {
                "valueReference": str(v.vr),
                "dependencies": " ".join(map(str, v.output_deps)),
                "dependenciesKind": " ".join("dependent" for _ in v.output_deps),
            },
        )
    for v in outputs:
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.vr), "dependencies": " ".join(map(str, v.initial_deps))})
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _build_description_fmi3(model: Model) -> str:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.name)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for f in _c_sources(model, 3):
        ET.SubElement(sfs, "SourceFile", name=f)
    _indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# ---------------------------------------------------------------------------
# build
# ---------------------------------------------------------------------------


def _check_platform(model: str, fmi_version: int) -> None:
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuBuildError(
            model, fmi_version, f"only x86_64 Linux binaries are built (this is {sys.platform}/{platform.machine()})"
        )


def stage_fmu(model_name: str, fmi_version: int, stage_dir: Path) -> Path:
    """Write modelDescription.xml and sources/ of one FMU into stage_dir (no binary)."""
    model = _check(model_name, fmi_version)
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    sources = stage_dir / "sources"
    sources.mkdir(parents=True)
    for f in COMMON_SOURCES:
        shutil.copy2(COMMON_DIR / f, sources / f)
    shutil.copy2(COMMON_DIR / GLUE[fmi_version], sources / GLUE[fmi_version])
    shutil.copy2(MODELS_DIR / model.c_file, sources / model.c_file)
    (sources / f"{model.name}_vars.h").write_text(_vars_header(model))
    if fmi_version == 2:
        md = _model_description_fmi2(model)
    else:
        md = _model_description_fmi3(model)
        (sources / "buildDescription.xml").write_text(_build_description_fmi3(model))
    (stage_dir / "modelDescription.xml").write_text(md)
    return stage_dir


def _compile(model: Model, fmi_version: int, stage_dir: Path) -> Path:
    gcc = shutil.which("gcc")
    if gcc is None:
        raise FmuBuildError(model.name, fmi_version, "gcc not found on PATH")
    sources = stage_dir / "sources"
    out_dir = stage_dir / "binaries" / BINARY_DIR[fmi_version]
    out_dir.mkdir(parents=True, exist_ok=True)
    binary = out_dir / f"{model.name}.so"
    cmd = [
        gcc,
        *CFLAGS,
        *EXTRA_FLAGS,
        f"-I{sources}",
        f"-I{fmi_include_dir()}",
        *[str(sources / f) for f in _c_sources(model, fmi_version)],
        "-o",
        str(binary),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError(
            model.name, fmi_version, f"gcc exited with status {proc.returncode}: {' '.join(cmd)}", proc.stderr
        )
    return binary


def zip_fmu(stage_dir: Path, archive: Path) -> Path:
    """Zip an extracted FMU directory into archive (atomically replaced)."""
    archive.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=archive.name + ".", suffix=".tmp", dir=archive.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(stage_dir.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(stage_dir).as_posix())
        os.chmod(tmp, 0o644)
        os.replace(tmp, archive)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return archive


def build_fmu(model_name: str, fmi_version: int, out_dir: Path | None = None) -> Path:
    """Build one FMU archive and return its path."""
    model = _check(model_name, fmi_version)
    _check_platform(model.name, fmi_version)
    out_dir = Path(out_dir) if out_dir is not None else FMUS_DIR
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{model.name}_fmi{fmi_version}_", dir=BUILD_DIR) as tmp:
        stage = stage_fmu(model.name, fmi_version, Path(tmp) / "fmu")
        _compile(model, fmi_version, stage)
        return zip_fmu(stage, out_dir / f"{model.name}_fmi{fmi_version}.fmu")


@contextlib.contextmanager
def _build_lock():
    """Serialize builds across processes (e.g. pytest-xdist workers)."""
    FMUS_DIR.mkdir(parents=True, exist_ok=True)
    with open(FMUS_DIR / ".build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build_fmus(out_dir: str | os.PathLike | None = None, force: bool = False) -> list[Path]:
    """Build the four archives (GuidedSpring, SpringDamperWall x FMI 2.0, 3.0).

    Archives that are up to date (newer than all their sources) are kept
    unless ``force`` is true.  Returns the paths of all four archives.
    Raises FmuBuildError if a build fails.
    """
    out = Path(out_dir) if out_dir is not None else FMUS_DIR
    paths = []
    with _build_lock():
        for name, model in MODELS.items():
            for version in FMI_VERSIONS:
                archive = out / f"{name}_fmi{version}.fmu"
                if force or _is_stale(model, version, archive):
                    build_fmu(name, version, out)
                paths.append(archive)
    return paths


def ensure_fmus() -> list[Path]:
    """Rebuild any archive in fmus/ that is missing or older than its sources."""
    return build_fmus(out_dir=None, force=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hybrid_systems.fmu_build", description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild even if the archives are up to date")
    parser.add_argument("--out-dir", type=Path, default=None, help="output folder (default: <repo>/fmus)")
    args = parser.parse_args(argv)
    try:
        paths = build_fmus(out_dir=args.out_dir, force=args.force)
    except FmuBuildError as exc:
        print(exc, file=sys.stderr)
        return 1
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
