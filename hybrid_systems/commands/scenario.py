"""``validate``, ``diagram`` and ``identify``: Drake's YAML loader, the schema and the
part kinds (what ``validate`` loads), no SciPy, matplotlib or pandas. The loading
of a scenario file that the other commands share is here."""

import json
import sys
import warnings

from hybrid_systems.commands.common import EXIT_OK
from hybrid_systems.config import IdealVelocityLoop, PiVelocityLoop
from hybrid_systems.diagrams import write_diagram
from hybrid_systems.errors import ConfigError
from hybrid_systems.scenario import load_scenario
from hybrid_systems.scenario_file import list_scenarios
from hybrid_systems.schema.common import UNEQUAL_T_VR_SPREAD_S
from hybrid_systems.validation import CouplingWarning
from hybrid_systems.velocity_loop import identify_velocity_loop

__all__ = ["load_scenario_args", "cmd_validate", "cmd_diagram", "cmd_identify"]


def load_scenario_args(args):
    """(scenario, name, folder) of a command's FILE, --scenario and --scenario_text,
    validated; the coupling warnings printed to stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CouplingWarning)
        scenario, name, scenario_dir = load_scenario(
            args.file, args.scenario, scenario_text=getattr(args, "scenario_text", None),
            allow_unstable_coupling=getattr(args, "allow_unstable_coupling", False))
    for item in caught:
        print(f"warning: {item.message}", file=sys.stderr)
    return scenario, name, scenario_dir


def cmd_validate(args):
    _, name, _ = load_scenario_args(args)
    print(f"{args.file} [{name}]: valid")
    return EXIT_OK


def cmd_diagram(args):
    names = [n for n, _ in list_scenarios(args.file)] if args.all else [args.scenario]
    for requested in names:
        scenario, name, scenario_dir = load_scenario(args.file, requested,
                                                     scenario_text=args.scenario_text)
        for p in write_diagram(scenario, name=name, scenario_dir=scenario_dir,
                               out_dir=args.out_dir):
            print(p)
    return EXIT_OK


def cmd_identify(args):
    config = PiVelocityLoop() if args.kind == "pi" else IdealVelocityLoop()
    if args.time_constants_s is not None:
        config.time_constants_s = _parse_time_constants(args.time_constants_s)
    result = identify_velocity_loop(config=config)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.to_table())
    return EXIT_OK


def _parse_time_constants(text):
    """``--time-constants-s``: 'unequal' or comma-separated seconds, all > 0."""
    if text.strip() == "unequal":
        return list(UNEQUAL_T_VR_SPREAD_S)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError("expected comma-separated numbers or 'unequal'",
                          field="--time-constants-s", value=text,
                          allowed="7 values > 0 (s), or unequal") from None
    if len(values) != 7 or not all(v > 0 and v < float("inf") for v in values):
        raise ConfigError("expected 7 time constants > 0, one per joint",
                          field="--time-constants-s", value=text,
                          allowed="7 values > 0 (s), or unequal")
    return values
