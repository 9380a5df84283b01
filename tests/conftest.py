"""Shared fixtures of the test suite; the shared rigs themselves are plain helpers in
tests/rigs.py (``from rigs import ...``), which this file makes importable."""

import sys
from pathlib import Path

import pytest

# The test modules import their shared rigs as ``rigs``: this folder on the path, whatever
# pytest's import mode.
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def built_fmus():
    """The project's FMUs, built into the FMU cache when missing (``ensure_fmus``)."""
    from hybrid_systems.fmu_build import ensure_fmus  # lazy: only the FMU tests need the build
    return ensure_fmus()
