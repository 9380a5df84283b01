"""The ``!AssemblyTask`` kind: the peg-in-hole reference sequence (docs/assembly.md).

The sequencer is ``control.assembly_task.AssemblyTaskSequencer`` (the station
wires it to the controller in place of the contact switch and the reference);
its metrics are ``assembly_metrics``. This module holds the task's and its
metrics' field rules, the fixture it needs (an environment kind with
``assembly_fixture``) and the force rows it drives.
"""

from hybrid_systems.config import AssemblyTask
from hybrid_systems.parts.kinds import TaskKind
from hybrid_systems.part_registry import kind_of, register

__all__ = ["AssemblyTaskKind", "KIND"]

_POSITIVE = ("period_s", "approach_height_m", "approach_speed_m_per_s", "descent_speed_m_per_s",
             "contact_threshold_N", "insertion_force_N", "entry_depth_m", "target_depth_m",
             "jam_progress_m", "jam_window_s", "contact_timeout_s", "max_force_N",
             "time_limit_s", "spiral_pitch_m", "spiral_speed_m_per_s", "spiral_max_radius_m",
             "spiral_drop_m")
_METRICS_POSITIVE = ("target_depth_m", "time_limit_s", "max_force_N", "contact_threshold_N",
                     "impact_window_s", "jam_window_s", "jam_progress_m", "jam_force_N")


class AssemblyTaskKind(TaskKind):
    config = AssemblyTask

    def validate(self, task, scenario, c, scenario_dir):
        """The task and its metrics (``c`` prefixed ``task``)."""
        root = c.root()
        env_kind = kind_of(scenario.environment)
        if not env_kind.assembly_fixture:
            c.add("", "an assembly task needs a !PegInHole environment (got "
                  f"!{type(scenario.environment).__name__})")
        for name in _POSITIVE:
            c.number(name, getattr(task, name), low=0.0, low_open=True)
        c.number("spiral_after_s", task.spiral_after_s, low=0.0, low_open=True,
                 allow_none=True)
        if (isinstance(task.target_depth_m, (int, float))
                and isinstance(task.entry_depth_m, (int, float))
                and task.target_depth_m <= task.entry_depth_m):
            c.add("target_depth_m", f"must exceed task.entry_depth_m = "
                  f"{task.entry_depth_m:g} m (got {task.target_depth_m!r})")
        am = scenario.assembly_metrics
        if env_kind.assembly_fixture:
            env_kind.validate_task(scenario.environment, task, am, root)
        allowed = [d for d in scenario.controller.task_directions if d != "z"]
        for i, d in enumerate(task.compliant_directions):
            c.choice(f"compliant_directions[{i}]", d, allowed)
        if task.period_s != scenario.controller.period_s:
            c.add("period_s", "must equal controller.period_s = "
                  f"{scenario.controller.period_s!r} s (the sequencer latches at the "
                  f"controller's samples); got {task.period_s!r}")
        if am is not None:
            for name in _METRICS_POSITIVE:
                root.number(f"assembly_metrics.{name}", getattr(am, name), low=0.0,
                            low_open=True)
            for name in ("lateral_tolerance_m", "depth_tolerance_m"):
                root.number(f"assembly_metrics.{name}", getattr(am, name), low=0.0)

    def force_directions(self, task):
        """The compliant x / y it names, then z (the insertion force)."""
        return [d for d in ("x", "y") if d in task.compliant_directions] + ["z"]

    def direction_lists(self, task):
        return [("compliant_directions", task.compliant_directions)]


KIND = register(AssemblyTaskKind())
