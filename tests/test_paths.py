"""hybrid_systems.locations (the data root, the cache folder, our FMUs' names) and
hybrid_systems.paths (the one FMU path resolver)."""

import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_systems import fmu_build, locations, paths
from hybrid_systems.errors import ConfigError, HybridSystemsError
from hybrid_systems.paths import FmuPathError, resolve_fmu_path

REPO = Path(__file__).resolve().parents[1]


def test_data_folders_of_a_checkout():
    assert locations.repository_root() == REPO
    assert locations.fmu_sources_dir() == REPO / "fmus" / "src"
    assert (locations.fmu_sources_dir() / "common" / "fmu_core.c").is_file()
    assert locations.scenarios_dir() == REPO / "scenarios"
    assert (locations.scenarios_dir() / "fig5_designed_fmu.yaml").is_file()
    assert fmu_build.SRC_DIR == locations.fmu_sources_dir()


def test_cache_dir_follows_the_environment_variable(tmp_path, monkeypatch):
    monkeypatch.setenv(locations.CACHE_DIR_ENV, str(tmp_path / "c"))
    assert locations.cache_dir() == tmp_path / "c"
    assert fmu_build.default_out_dir().parent == tmp_path / "c" / "fmus"
    monkeypatch.setenv(locations.CACHE_DIR_ENV, "")
    import platformdirs
    assert locations.cache_dir() == Path(platformdirs.user_cache_dir("hybrid-systems", appauthor=False))


def test_paths_imports_neither_pydrake_nor_fmpy():
    code = ("import sys, hybrid_systems.paths; "
            "print(sorted(m for m in ('pydrake', 'fmpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("spelling", ["fmus/GuidedSpring_fmi2.fmu", "GuidedSpring_fmi2.fmu"])
def test_our_fmus_resolve_to_the_cache_build(spelling, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing of that name here
    path = resolve_fmu_path(spelling, scenario_dir=tmp_path / "scenarios")
    assert path == fmu_build.fmu_path("GuidedSpring", 2)
    assert path.is_absolute() and path.is_file()


def test_a_file_next_to_the_scenario_wins_and_absolute_paths_are_taken_as_is(tmp_path):
    local = tmp_path / "fmus" / "GuidedSpring_fmi3.fmu"
    local.parent.mkdir()
    local.write_bytes(fmu_build.ensure_fmu("GuidedSpring", 3).read_bytes())
    assert resolve_fmu_path("fmus/GuidedSpring_fmi3.fmu", tmp_path) == local
    vendor = tmp_path / "vendor.fmu"
    vendor.write_bytes(b"whatever")  # existence is all the resolver checks
    assert resolve_fmu_path(str(vendor)) == vendor
    assert resolve_fmu_path("vendor.fmu", tmp_path) == vendor


def test_the_current_folder_is_searched_after_the_scenario_folder(tmp_path, monkeypatch):
    (tmp_path / "here.fmu").write_bytes(b"x")
    monkeypatch.chdir(tmp_path)
    assert resolve_fmu_path("here.fmu", tmp_path / "elsewhere") == tmp_path / "here.fmu"


def test_stale_archives_in_the_checkouts_fmus_folder_are_not_used_for_our_names(tmp_path,
                                                                               monkeypatch):
    fake_root = tmp_path / "checkout"
    (fake_root / "fmus").mkdir(parents=True)
    stale = fake_root / "fmus" / "GuidedSpring_fmi2.fmu"
    stale.write_bytes(b"an old build")
    monkeypatch.setattr(paths, "repository_root", lambda: fake_root)
    monkeypatch.chdir(fake_root)
    assert resolve_fmu_path("fmus/GuidedSpring_fmi2.fmu") == fmu_build.fmu_path("GuidedSpring", 2)
    # any other name in that folder is found there
    other = fake_root / "fmus" / "Vendor.fmu"
    other.write_bytes(b"x")
    assert resolve_fmu_path("Vendor.fmu", tmp_path / "nowhere") == other


def test_not_found_lists_every_place_looked_in(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FmuPathError) as info:
        resolve_fmu_path("vendor/Missing.fmu", tmp_path / "scen")
    err = info.value
    assert isinstance(err, ConfigError) and isinstance(err, ValueError)
    assert isinstance(err, HybridSystemsError)
    assert err.field == "environment.fmu_path" and str(err).startswith("environment.fmu_path: ")
    assert "not found: 'vendor/Missing.fmu'" in str(err)
    expected = [tmp_path / "scen" / "vendor/Missing.fmu", tmp_path / "vendor/Missing.fmu",
                locations.repository_root() / "vendor/Missing.fmu",
                locations.repository_root() / "fmus" / "vendor/Missing.fmu"]
    assert err.searched == expected
    for place in expected:
        assert str(place) in str(err)
    assert "GuidedSpring_fmi2.fmu" in str(err)  # lists our own names


def test_our_names_in_another_folder_say_how_to_build_them(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FmuPathError, match=r"one of the project's own FMUs: write "
                                           r"'fmus/GuidedSpring_fmi3.fmu'.*"
                                           r"hybrid-sim build-fmus --out-dir vendor"):
        resolve_fmu_path("vendor/GuidedSpring_fmi3.fmu", tmp_path)
    with pytest.raises(FmuPathError, match=r"spelled \['GuidedSpring_fmi2.fmu'"):
        resolve_fmu_path("guidedspring_FMI2.fmu", tmp_path)


def test_a_directory_is_reported_as_such(tmp_path):
    (tmp_path / "my.fmu").mkdir()
    with pytest.raises(FmuPathError, match=r"'my.fmu' is a directory, not an FMU file") as info:
        resolve_fmu_path("my.fmu", tmp_path)
    assert info.value.is_directory
    assert "not found" not in str(info.value)
    with pytest.raises(FmuPathError, match="is a directory"):
        resolve_fmu_path(tmp_path / "my.fmu")


@pytest.mark.parametrize("value", ["", "   ", None])
def test_an_empty_path_is_an_error(value):
    with pytest.raises(FmuPathError, match="is empty"):
        resolve_fmu_path(value)


def test_a_failed_build_of_our_fmu_is_a_path_error_with_the_cause(tmp_path, monkeypatch):
    def broken(model, version):
        raise fmu_build.FmuBuildError(model, version, "gcc not found on PATH")

    monkeypatch.setattr(fmu_build, "ensure_fmu", broken)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FmuPathError, match=r"own FMU, but building it into .* failed: building "
                                           r"SpringDamperWall \(FMI 2.0\) failed: gcc not found"
                                           r".*hybrid-sim build-fmus") as info:
        resolve_fmu_path("fmus/SpringDamperWall_fmi2.fmu", tmp_path)
    assert isinstance(info.value.__cause__, fmu_build.FmuBuildError)


def test_own_fmu_names():
    assert locations.own_fmu_names() == ["GuidedSpring_fmi2.fmu", "GuidedSpring_fmi3.fmu",
                                     "SpringDamperWall_fmi2.fmu", "SpringDamperWall_fmi3.fmu",
                                     "VelocityControlledArm_fmi2.fmu",
                                     "VelocityControlledArm_fmi3.fmu",
                                     "CartesianApproach_fmi2.fmu", "CartesianApproach_fmi3.fmu"]
    assert locations.parse_own_fmu_name("SpringDamperWall_fmi3.fmu") == ("SpringDamperWall", 3)
    assert locations.parse_own_fmu_name("GuidedSpring_fmi4.fmu") is None
    assert locations.parse_own_fmu_name("Other_fmi2.fmu") is None
    assert tuple(fmu_build.MODELS) == locations.OWN_FMU_MODELS
