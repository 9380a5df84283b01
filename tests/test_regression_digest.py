"""Behaviour pinned bit for bit: the paper's Fig. 3-5 runs, native and FMU.

Each run's ``signals.csv`` must hash to the digest stored in
``tests/data/signals_digests.json``. A refactoring must leave every digest
unchanged; a deliberate change of behaviour regenerates them with

    HYBRID_SIM_REGENERATE_DIGESTS=1 python3 -m pytest -q tests/test_regression_digest.py

and the commit says which run changed, by how much and why.
"""

import hashlib
import json
import os
from pathlib import Path

import pytest

from hybrid_systems.runner import run_scenario
from hybrid_systems.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
DIGESTS = Path(__file__).with_name("data") / "signals_digests.json"
RUNS = ("fig3_damping_40", "fig4_damping_5", "fig5_designed",
        "fig3_damping_40_fmu", "fig4_damping_5_fmu", "fig5_designed_fmu")
REGENERATE = os.environ.get("HYBRID_SIM_REGENERATE_DIGESTS") == "1"


def _stored():
    return json.loads(DIGESTS.read_text()) if DIGESTS.is_file() else {}


@pytest.mark.parametrize("name", RUNS)
def test_signals_are_bitwise_unchanged(name, tmp_path):
    scenario, loaded_name, folder = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    result = run_scenario(scenario, name=loaded_name, out_dir=tmp_path, scenario_dir=folder,
                          progress=False)
    assert result.ok, result.metrics
    digest = hashlib.sha256((tmp_path / "signals.csv").read_bytes()).hexdigest()
    if REGENERATE:
        stored = _stored()
        stored[name] = digest
        DIGESTS.write_text(json.dumps(dict(sorted(stored.items())), indent=2) + "\n")
        pytest.skip(f"regenerated the digest of {name}")
    stored = _stored()
    assert name in stored, f"no stored digest for {name}: regenerate deliberately"
    assert digest == stored[name], (
        f"{name}: signals.csv changed (sha256 {digest}, stored {stored[name]})")
