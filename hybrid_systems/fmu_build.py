"""Build the project's own FMUs (C99, FMI 2.0 and FMI 3.0 Co-Simulation): the
environments, the velocity-controlled arm of eq. (6), the reference and the
hybrid controller.

The variable tables of :mod:`hybrid_systems.fmu_models` are the single source
of truth: this module writes them into each ``modelDescription.xml`` and into
a generated C header (``<Model>_vars.h``) that the C sources include, so the
XML and the binary cannot disagree about value references, defaults or
causalities.

Usage::

    hybrid-sim build-fmus [--force] [--out-dir DIR]
    python -m hybrid_systems.fmu_build [--force] [--out-dir DIR]

By default archives go to the per-user cache,
``<cache>/fmus/<source key>/<Model>_fmi<2|3>.fmu`` (:func:`default_out_dir`;
``<cache>`` is :func:`hybrid_systems.locations.cache_dir`), never into the package
folder. The source key is a digest of everything an archive is built from, so
builds of different sources never overwrite each other. Test builds
(``test_hooks=True``) add the ``fail_at_time`` and ``abort_at_time``
parameters, compiled in with ``-DHS_TEST_HOOKS``. See docs/fmus.md.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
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

import numpy as np

from hybrid_systems import fmu_models, locations
from hybrid_systems.errors import HybridSystemsError
from hybrid_systems.fmu_models import (_C_KIND, CONTROLLER_C_FILE, CONTROLLER_SOURCES, MODELS,
                                       UNITS, Model, Variable, controller_model,
                                       controller_model_name)

__all__ = [
    "FmuBuildError",
    "MODELS",
    "FMI_VERSIONS",
    "TEST_HOOK_PARAMETERS",
    "build_fmu",
    "build_fmus",
    "ensure_fmu",
    "ensure_fmus",
    "fmu_path",
    "default_out_dir",
    "source_key",
    "fmi_include_dir",
    "build_controller_fmu",
    "ensure_controller_fmu",
    "main",
]

SRC_DIR = locations.fmu_sources_dir()
COMMON_DIR = SRC_DIR / "common"
MODELS_DIR = SRC_DIR / "models"

FMI_VERSIONS = locations.OWN_FMI_VERSIONS

#: Parameters only a test build (``test_hooks=True``, ``-DHS_TEST_HOOKS``) has.
TEST_HOOK_PARAMETERS = ("fail_at_time", "abort_at_time")
TEST_HOOKS_FLAG = "-DHS_TEST_HOOKS"

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
# Keep internal symbols private (only the fmi2*/fmi3* functions are exported,
# they carry visibility("default") from the FMI headers) and refuse to link
# if anything outside libc and libm would be needed at load time.
EXTRA_FLAGS = ["-fvisibility=hidden", "-Wl,-z,defs"]
# The math library (sqrt, sin, atan2 of the controller's kinematics), after the sources.
LDLIBS = ["-lm"]


class FmuBuildError(HybridSystemsError, RuntimeError):
    """Raised when an FMU cannot be built; names the model and carries gcc's stderr."""

    def __init__(self, model: str, fmi_version: int, message: str, stderr: str = ""):
        self.model = model
        self.fmi_version = fmi_version
        self.stderr = stderr
        text = f"building {model} (FMI {fmi_version}.0) failed: {message}"
        if stderr:
            text += "\n--- compiler output ---\n" + stderr.rstrip()
        super().__init__(text)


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


def _check(model: str, fmi_version: int, test_hooks: bool = False) -> Model:
    if model not in MODELS:
        raise KeyError(f"unknown model {model!r}; known: {sorted(MODELS)}")
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {list(FMI_VERSIONS)}, not {fmi_version!r}")
    return fmu_models.model_with_test_hooks(model) if test_hooks else MODELS[model]


def source_key() -> str:
    """Digest (16 hex digits) of every input of the builds: the C sources, this
    module (the XML writers), fmu_models (the metadata) and the compiler flags."""
    digest = hashlib.sha256()
    extra = sorted({f for m in MODELS.values() for f in m.extra_sources} | set(CONTROLLER_SOURCES))
    files = [COMMON_DIR / f for f in (*COMMON_SOURCES, *GLUE.values(), *extra)]
    files += [MODELS_DIR / m.c_file for m in MODELS.values()]
    files += [MODELS_DIR / CONTROLLER_C_FILE]
    files += [Path(__file__).resolve(), Path(fmu_models.__file__).resolve()]
    for f in files:
        digest.update(f.name.encode() + b"\0")
        try:
            digest.update(f.read_bytes())
        except FileNotFoundError:
            digest.update(b"<missing>")
        digest.update(b"\0")
    digest.update(" ".join(CFLAGS + EXTRA_FLAGS + LDLIBS).encode())
    return digest.hexdigest()[:16]


def model_token(model: Model) -> str:
    """GUID / instantiationToken; changes whenever the interface or a source changes."""
    text = (model.name + "|" + "|".join(repr(v) for v in model.variables)
            + f"|test_hooks={model.test_hooks}|defines={model.defines}|sources={source_key()}")
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "hybrid_systems:" + text)) + "}"


def default_out_dir() -> Path:
    """Where builds go by default: ``<cache>/fmus/<source key>`` (not created here)."""
    return locations.cache_dir() / "fmus" / source_key()


def fmu_path(model: str, fmi_version: int) -> Path:
    """Path of the archive ``<default_out_dir>/<model>_fmi<fmi_version>.fmu`` (not built
    here; :func:`ensure_fmu` builds it)."""
    _check(model, fmi_version)
    return default_out_dir() / f"{model}_fmi{fmi_version}.fmu"


def fmi_include_dir() -> Path:
    """Folder with the standard FMI headers shipped in the fmpy wheel."""
    # lazy: fmpy (60-90 ms) only to find its headers for a build; `validate` imports this module
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise FileNotFoundError(f"FMI headers not found in {path}")
    return path


def _archive_token(archive: Path, fmi_version: int) -> str | None:
    """The guid / instantiationToken of an archive, None if it is not a readable FMU of
    this FMI version with its binary."""
    try:
        with zipfile.ZipFile(archive) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
            names = set(zf.namelist())
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None
    binary = f"binaries/{BINARY_DIR[fmi_version]}/{root.get('modelName')}.so"
    if root.get("fmiVersion") != f"{fmi_version}.0" or binary not in names:
        return None
    return root.get("guid") or root.get("instantiationToken")


def _is_stale(model: Model, fmi_version: int, archive: Path) -> bool:
    """True unless ``archive`` is an FMU built from the current sources and metadata
    (its token, a digest of both, equals the model's)."""
    if not archive.is_file():
        return True
    return _archive_token(archive, fmi_version) != model_token(model)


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
        f"/* {model.vars_header_name} - GENERATED by hybrid_systems/fmu_build.py, do not edit. */",
        f"#ifndef HS_{model.name.upper()}_VARS_H",
        f"#define HS_{model.name.upper()}_VARS_H",
        "",
        f'#define HS_GENERATED_IDENTIFIER "{model.name}"',
        f'#define HS_GENERATED_TOKEN "{model_token(model)}"',
        f"#define HS_GENERATED_NUM_VARS {n}u",
        "#if HS_GENERATED_NUM_VARS >= HS_MAX_VARS",
        '#error "more variables than HS_MAX_VARS (model.h)"',
        "#endif",
        *[f"#define {name} {value}" for name, value in model.defines],
        "",
    ]
    if model.test_hooks:
        lines += ["/* A test build: it declares the test hooks, so it must be compiled with them. */",
                  "#ifndef HS_TEST_HOOKS",
                  f'#error "this {model.name} variant declares the test hooks: compile with '
                  f'{TEST_HOOKS_FLAG}"',
                  "#endif", ""]
    else:
        lines += ["/* A shipped build: no test hooks. */",
                  "#ifdef HS_TEST_HOOKS",
                  f'#error "this {model.name} variant has no test hooks: compile without '
                  f'{TEST_HOOKS_FLAG}"',
                  "#endif", ""]
    for v in model.variables:
        lines.append(f"#define VR_{v.name} {v.vr}u")
    lines.append("")
    for name, groups in model.c_arrays:
        lines.append(f"#define {name} {_c_initializer(groups)}")
    lines += ["", "#define HS_GENERATED_VAR_TABLE { \\", '    {"time", HS_KIND_LOCAL, 0.0, 0.0, 0}, \\']
    for vr in range(1, n + 1):
        v = by_vr[vr]
        kind = _C_KIND[(v.causality, v.variability)]
        start = _c_double(v.start if v.start is not None else 0.0)
        vmin = _c_double(v.min) if v.min is not None else "-1.0e308"
        lines.append(f'    {{"{v.name}", {kind}, {start}, {vmin}, {int(v.min_open)}}}, \\')
    lines += ["}", "", "#endif", ""]
    return "\n".join(lines)


def _c_initializer(names) -> str:
    """A C initializer of value-reference macros: a name, or nested tuples of names."""
    if isinstance(names, str):
        return f"VR_{names}"
    return "{" + ", ".join(_c_initializer(n) for n in names) + "}"


def _indent(elem: ET.Element) -> None:
    ET.indent(elem, space="  ")


def _unit_definitions(parent: ET.Element, model: Model) -> None:
    used = sorted({v.unit for v in model.variables if v.unit is not None} | {"s"})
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
    return ["fmu_core.c", GLUE[fmi_version], model.c_file,
            *[f for f in model.extra_sources if f.endswith(".c")]]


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
    attrs = {"unit": v.unit} if v.unit is not None else {}
    if v.start is not None:
        attrs["start"] = _fmt(v.start)
    if v.min is not None and not v.min_open:
        attrs["min"] = _fmt(v.min)
    return attrs


def _root_attributes(model: Model, version: int) -> dict:
    """The fmiModelDescription attributes; the model's token is FMI 2's guid and FMI 3's
    instantiationToken."""
    attrs = {"fmiVersion": f"{version}.0", "modelName": model.name,
             "guid" if version == 2 else "instantiationToken": model_token(model),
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
        attrs = {"index": str(index[v.vr])}
        if v.initial_deps is not None:
            attrs["dependencies"] = " ".join(str(index[d]) for d in v.initial_deps)
        ET.SubElement(init_el, "Unknown", attrs)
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
        attrs = {"valueReference": str(v.vr)}
        if v.initial_deps is not None:
            attrs["dependencies"] = " ".join(map(str, v.initial_deps))
        ET.SubElement(ms, "InitialUnknown", attrs)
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


def stage_fmu(model_name: str, fmi_version: int, stage_dir: Path, test_hooks: bool = False) -> Path:
    """Write modelDescription.xml and sources/ of one FMU into stage_dir (no binary)."""
    return _stage_model(_check(model_name, fmi_version, test_hooks), fmi_version, stage_dir)


def _stage_model(model: Model, fmi_version: int, stage_dir: Path) -> Path:
    """:func:`stage_fmu` of a Model object (the controller's are made per joint count)."""
    stage_dir = Path(stage_dir)
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    sources = stage_dir / "sources"
    sources.mkdir(parents=True)
    for f in (*COMMON_SOURCES, *model.extra_sources):
        shutil.copy2(COMMON_DIR / f, sources / f)
    shutil.copy2(COMMON_DIR / GLUE[fmi_version], sources / GLUE[fmi_version])
    for f in model.extra_sources:
        shutil.copy2(COMMON_DIR / f, sources / f)
    shutil.copy2(MODELS_DIR / model.c_file, sources / model.c_file)
    (sources / model.vars_header_name).write_text(_vars_header(model))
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
        *([TEST_HOOKS_FLAG] if model.test_hooks else []),
        f"-I{sources}",
        f"-I{fmi_include_dir()}",
        *[str(sources / f) for f in _c_sources(model, fmi_version)],
        "-o",
        str(binary),
        *LDLIBS,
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


def _out_dir(out_dir, test_hooks: bool) -> Path:
    if out_dir is not None:
        return Path(out_dir).expanduser().resolve()
    # Test builds never take the shipped archives' place in the cache.
    return default_out_dir() / "test_hooks" if test_hooks else default_out_dir()


def build_fmu(model_name: str, fmi_version: int, out_dir: str | os.PathLike | None = None,
              test_hooks: bool = False) -> Path:
    """Build one FMU archive ``<out_dir>/<model>_fmi<version>.fmu`` and return its path.

    Parameters
    ----------
    model_name : str
        One of :data:`MODELS` (``GuidedSpring``, ``SpringDamperWall``).
    fmi_version : int
        2 or 3.
    out_dir : path, optional
        Output folder (created). Default: :func:`default_out_dir`, or its
        ``test_hooks/`` subfolder for a test build.
    test_hooks : bool
        A test build: compiled with ``-DHS_TEST_HOOKS`` and declaring the
        tunable parameters ``fail_at_time`` (doStep returns Error once the end
        of the step reaches it) and ``abort_at_time`` (doStep calls abort()
        there), both in s, -1 = never. The shipped archives have neither.
    """
    model = _check(model_name, fmi_version, test_hooks)
    return _build_model(model, fmi_version, _out_dir(out_dir, test_hooks))


def _build_model(model: Model, fmi_version: int, out: Path) -> Path:
    _check_platform(model.name, fmi_version)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{model.name}_fmi{fmi_version}_", dir=out) as tmp:
        stage = _stage_model(model, fmi_version, Path(tmp) / "fmu")
        _compile(model, fmi_version, stage)
        return zip_fmu(stage, out / f"{model.name}_fmi{fmi_version}.fmu")


def build_controller_fmu(num_joints: int, fmi_version: int,
                         out_dir: str | os.PathLike | None = None,
                         start_values: dict | None = None, test_hooks: bool = False) -> Path:
    """Build the controller FMU ``<out_dir>/HybridController<n>_fmi<version>.fmu``.

    ``start_values`` as in :func:`controller_model`; ``out_dir`` default:
    :func:`default_out_dir` (only for the default start values: a build with
    other start values needs its own folder, as it has another token).
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {list(FMI_VERSIONS)}, not {fmi_version!r}")
    if out_dir is None and (start_values or test_hooks):
        raise ValueError("a controller build with start values or test hooks needs an out_dir")
    model = controller_model(num_joints, start_values, test_hooks)
    out = default_out_dir() if out_dir is None else Path(out_dir).expanduser().resolve()
    return _build_model(model, fmi_version, out)


def ensure_controller_fmu(num_joints: int, fmi_version: int) -> Path:
    """The controller FMU with default start values in the cache, built if missing or stale
    (the Drake loop sets every parameter before initialization)."""
    model = controller_model(num_joints)
    out = default_out_dir()
    archive = out / f"{model.name}_fmi{fmi_version}.fmu"
    if not _is_stale(model, fmi_version, archive):
        return archive
    with _build_lock(out):
        if _is_stale(model, fmi_version, archive):
            build_controller_fmu(num_joints, fmi_version)
    return archive


@contextlib.contextmanager
def _build_lock(out_dir: Path):
    """Serialize builds into one folder across processes (e.g. pytest-xdist workers)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / ".build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build_fmus(out_dir: str | os.PathLike | None = None, force: bool = False,
               test_hooks: bool = False) -> list[Path]:
    """Build every shipped archive (each of :data:`MODELS` x FMI 2.0, 3.0).

    Archives that are up to date (built from the current sources and metadata,
    which their token records) are kept unless ``force`` is true. ``out_dir``
    and ``test_hooks`` as in :func:`build_fmu`. Returns the paths of all the
    archives. Raises FmuBuildError if a build fails.
    """
    out = _out_dir(out_dir, test_hooks)
    paths_ = []
    with _build_lock(out):
        for name in MODELS:
            for version in FMI_VERSIONS:
                archive = out / f"{name}_fmi{version}.fmu"
                if force or _is_stale(_check(name, version, test_hooks), version, archive):
                    build_fmu(name, version, out, test_hooks)
                paths_.append(archive)
    return paths_


def ensure_fmu(model_name: str, fmi_version: int) -> Path:
    """The shipped archive of one model and FMI version in the cache, built if it is
    missing or stale: the one place where the project builds its FMUs on demand."""
    model = _check(model_name, fmi_version)
    out = default_out_dir()
    archive = out / f"{model.name}_fmi{fmi_version}.fmu"
    if not _is_stale(model, fmi_version, archive):  # the fast path takes no lock
        return archive
    with _build_lock(out):
        if _is_stale(model, fmi_version, archive):
            build_fmu(model.name, fmi_version, out)
    return archive


def ensure_fmus() -> list[Path]:
    """All shipped archives in the cache, each built if missing or stale."""
    return [ensure_fmu(name, version) for name in MODELS for version in FMI_VERSIONS]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hybrid_systems.fmu_build", description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="rebuild even if the archives are up to date")
    parser.add_argument("--out-dir", type=Path, default=None,
                        help=f"output folder (default: the per-user cache, now {default_out_dir()})")
    args = parser.parse_args(argv)
    try:
        built = build_fmus(out_dir=args.out_dir, force=args.force)
    except FmuBuildError as exc:
        print(exc, file=sys.stderr)
        return 1
    for p in built:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
