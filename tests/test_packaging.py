"""Install anywhere: the package data of a non-editable install, and the install itself.

The slow test makes a fresh venv, ``pip install``s the checkout into it (not
editable) and runs ``hybrid-sim`` from an empty folder on a copy of
fig5_designed_fmu.yaml, with the FMU cache in a temporary folder.
"""

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from hybrid_systems import locations

REPO = Path(__file__).resolve().parents[1]


def _setuptools_config():
    return tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_subpackage_is_listed_for_setuptools():
    listed = set(_setuptools_config()["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts)
             for p in (REPO / "hybrid_systems").rglob("__init__.py")}
    assert found <= listed, f"add {sorted(found - listed)} to [tool.setuptools] packages"


def test_the_data_packages_map_to_the_top_level_folders():
    config = _setuptools_config()
    mapping = config["package-dir"]
    assert mapping == {"hybrid_systems._fmu_sources": "fmus/src",
                       "hybrid_systems._scenarios": "scenarios"}
    assert set(mapping) <= set(config["packages"])
    data = config["package-data"]
    import glob
    sources = {Path(f).relative_to(REPO / "fmus/src").as_posix()
               for pattern in data["hybrid_systems._fmu_sources"]
               for f in glob.glob(str(REPO / "fmus/src" / pattern))}
    on_disk = {p.relative_to(REPO / "fmus/src").as_posix()
               for p in (REPO / "fmus/src").rglob("*") if p.is_file()}
    assert sources == on_disk  # every C source and header is shipped
    from hybrid_systems import fmu_build, fmu_models
    needed = {f"common/{f}" for f in (*fmu_build.COMMON_SOURCES, *fmu_build.GLUE.values())}
    needed |= {f"models/{m.c_file}" for m in fmu_models.MODELS.values()}
    needed |= {f"models/{fmu_models.CONTROLLER_C_FILE}"}
    needed |= {f"common/{f}" for f in fmu_models.CONTROLLER_SOURCES}
    assert needed <= sources
    assert data["hybrid_systems._scenarios"] == ["*.yaml", "sweeps/*.yaml"]


def _run(cmd, **kwargs):
    proc = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{cmd}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    return proc


@pytest.mark.slow
def test_pip_install_into_a_venv_runs_the_fmu_scenario_from_an_empty_folder(tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the FMUs")
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)])
    python = venv / "bin" / "python"
    # Install from a clean copy: pip builds in the source tree, and a build/ folder left
    # there by an earlier install would be installed again (stale files included).
    source = tmp_path / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache", "results", "*.fmu"))
    _run([str(venv / "bin" / "pip"), "install", "-q", "--no-deps", str(source)], timeout=600)
    shutil.rmtree(source)  # the install must not need its source
    empty = tmp_path / "empty"
    empty.mkdir()
    anywhere = tmp_path / "anywhere"
    anywhere.mkdir()
    shutil.copy(REPO / "scenarios" / "fig5_designed_fmu.yaml", anywhere)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env[locations.CACHE_DIR_ENV] = str(tmp_path / "cache")
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"

    where = _run([str(python), "-c", "import hybrid_systems, hybrid_systems.locations as p; "
                  "print(hybrid_systems.__file__); print(p.repository_root()); "
                  "print(p.fmu_sources_dir()); print(p.scenarios_dir())"],
                 cwd=empty, env=env).stdout.split("\n")
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=empty, env=env).stdout.strip())
    package = site / "hybrid_systems"
    assert Path(where[0]) == package / "__init__.py"
    assert where[1] == "None"  # not a checkout
    assert Path(where[2]) == package / "_fmu_sources"
    assert Path(where[3]) == package / "_scenarios"
    assert (package / "_scenarios" / "fig5_designed_fmu.yaml").is_file()
    before = sorted(p for p in package.rglob("*") if "__pycache__" not in p.parts)

    run = _run([str(venv / "bin" / "hybrid-sim"), "run", str(anywhere / "fig5_designed_fmu.yaml"),
                "--scenario_text", "{duration_s: 0.6}"], cwd=empty, env=env, timeout=600)
    assert "status=ok" in run.stdout
    results = empty / "results" / "fig5_designed_fmu"
    assert (results / "metrics.json").is_file() and (results / "signals.csv").is_file()
    built = sorted((tmp_path / "cache" / "fmus").glob("*/GuidedSpring_fmi2.fmu"))
    assert len(built) == 1  # our FMU was built into the cache ...
    after = sorted(p for p in package.rglob("*") if "__pycache__" not in p.parts)
    assert after == before  # ... and nothing into site-packages

    out = tmp_path / "out"
    listed = _run([str(venv / "bin" / "hybrid-sim"), "build-fmus", "--out-dir", str(out)],
                  cwd=empty, env=env).stdout.split()
    assert sorted(Path(p).name for p in listed) == sorted(locations.own_fmu_names())
    assert all((out / name).is_file() for name in locations.own_fmu_names())
