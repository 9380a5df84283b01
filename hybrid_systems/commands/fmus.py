"""``build-fmus``, ``export-ssp``, ``export-controller``: the FMUs and what is built
from them (fmpy, the controller modules)."""

from pathlib import Path

from hybrid_systems.commands.common import EXIT_OK, writable_folder
from hybrid_systems.commands.scenario import load_scenario_args
from hybrid_systems.controller_export import export_controller
from hybrid_systems.fmu_build import build_fmus
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.ssp import ssp_system, write_ssp

__all__ = ["cmd_build_fmus", "cmd_export_ssp", "cmd_export_controller"]


def cmd_build_fmus(args):
    for path in build_fmus(out_dir=args.out_dir, force=args.force):
        print(path)
    return EXIT_OK


def cmd_export_ssp(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    system = ssp_system(scenario, scenario_dir, fmi_version=args.fmi_version, name=name,
                        output_lead=not args.no_output_lead)
    out = Path(args.out) if args.out is not None else Path(f"{name}.ssp")
    writable_folder(out.resolve().parent)
    path = write_ssp(system, out)
    print(f"{name}: {path} ({len(system.components)} FMUs, {len(system.connections)} "
          f"connections, {system.duration_s:g} s at a {system.base_step_s:g} s base step)")
    return EXIT_OK


def cmd_export_controller(args):
    scenario, name, scenario_dir = load_scenario_args(args)
    resolved = resolve_scenario(scenario, scenario_dir, validate=False)
    out = writable_folder(Path(args.out))
    result = export_controller(resolved, name=name, out_dir=out,
                               fmi_versions=tuple(args.fmi_version or (2, 3)))
    for path in result.fmus:
        print(path)
    print(result.readme)
    return EXIT_OK
