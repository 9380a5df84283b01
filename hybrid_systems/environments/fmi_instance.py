"""PROVISIONAL (replaced by the FMU branch)."""
from dataclasses import dataclass


@dataclass
class _Info:
    start: float


def fmu_parameters(path):
    from fmpy import read_model_description
    md = read_model_description(str(path))
    return {v.name: _Info(float(v.start) if v.start is not None else None)
            for v in md.modelVariables if v.causality == "parameter"}
