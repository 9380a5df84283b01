"""Shared fixtures of the test suite; the shared rigs themselves are plain helpers in
tests/rigs.py (``from rigs import ...``), which this file makes importable."""

import sys
from pathlib import Path

import pytest

# The builders under test (ConfigureArmServos, AddHybridController, ...) look a config's
# kind up in the part registry, which imports no kind; this registers the built-in ones,
# as the scenario loader, the station and the CLI do (an integrator imports it once).
import hybrid_systems.parts  # noqa: F401,E402

# The test modules import their shared rigs as ``rigs``: this folder on the path, whatever
# pytest's import mode.
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def built_fmus():
    """The project's FMUs, built into the FMU cache when missing (``ensure_fmus``)."""
    from hybrid_systems.fmu_build import ensure_fmus  # lazy: only the FMU tests need the build
    return ensure_fmus()
