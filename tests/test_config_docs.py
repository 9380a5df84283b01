"""Every scenario field is documented where it is declared (meaning, unit, default)."""

import ast
import dataclasses
import inspect
import typing
from typing import Optional
from pathlib import Path

import pytest

from hybrid_systems import config
from hybrid_systems.schema import control, environments

# The schema: config.py (the root and its public face) and the parts it
# re-exports (scenario.py loads and validates it).
MODULES = [config, control, environments]


def _dataclass_nodes(module):
    """The schema's dataclasses declared in ``module`` (Problem is not schema)."""
    tree = ast.parse(Path(module.__file__).read_text())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name != "Problem":
            cls = getattr(module, node.name, None)
            if cls is not None and dataclasses.is_dataclass(cls):
                yield cls, node


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_every_field_has_a_comment_above_it(module):
    lines = Path(module.__file__).read_text().splitlines()
    undocumented = []
    count = 0
    for cls, node in _dataclass_nodes(module):
        assert inspect.getdoc(cls), f"{cls.__name__} has no docstring"
        for stmt in node.body:
            if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
                count += 1
                above = lines[stmt.lineno - 2].strip()
                if not above.startswith("#"):
                    undocumented.append(f"{cls.__name__}.{stmt.target.id}")
    assert count > 20 if module is config else count > 5
    assert not undocumented, f"fields without a comment: {undocumented}"


UNIT_SUFFIXES = ("_N_per_m", "_N_s_per_m", "_N_m_s_per_rad", "_N_m_per_rad", "_kg", "_s",
                 "_N", "_N_m", "_m", "_m_per_s", "_rad", "_per_s", "_rad_per_s")
#: Physical-sounding fields that are dimensionless or whose unit is stated by
#: their class (documented in the comment above them).
DIMENSIONLESS = {"damping", "damping_ratio", "manipulability_threshold", "integral_ratio",
                 "setpoint_weight", "friction_coefficient", "desired_force", "value"}


def test_unit_suffixes_on_physical_fields():
    words = ("stiffness", "damping", "mass", "period", "threshold", "speed", "distance", "gap",
             "time", "gain", "bias", "noise", "offset", "size", "length", "position")
    numeric = {float, Optional[float], list[float], Optional[list[float]]}
    missing = []
    for module in MODULES:
        for cls, _ in _dataclass_nodes(module):
            hints = typing.get_type_hints(cls)
            for f in dataclasses.fields(cls):
                if hints[f.name] not in numeric:
                    continue
                if f.name in DIMENSIONLESS or not any(w in f.name for w in words):
                    continue
                if not f.name.endswith(UNIT_SUFFIXES) and f.name not in (
                        "position_input",):
                    missing.append(f"{cls.__name__}.{f.name}")
    assert not missing, f"fields without a unit suffix: {missing}"
