"""The ``!Wall`` kind: a fixed box the tool touches, stiff or soft by its contact.

The Drake model is ``environments.native.AddWall``.
"""

import numpy as np

from hybrid_systems.config import Wall
from hybrid_systems.environments.native import AddWall
from hybrid_systems.parts.environments._native import (check_contact_fields, surface_geometry,
                                                      tool_names)
from hybrid_systems.parts.kinds import ContactMonitor, EnvironmentKind
from hybrid_systems.part_registry import register

__all__ = ["WallKind", "KIND"]


class WallKind(EnvironmentKind):
    config = Wall
    touches_tool_tip = True

    def validate(self, env, scenario, c, scenario_dir):
        c.vector("surface_position_m", env.surface_position_m, length=3, allow_none=True)
        c.number("gap_m", env.gap_m, low=0.0, low_open=True)
        c.unit_vector("normal", env.normal)
        c.vector("size_m", env.size_m, length=3, low=0.0, low_open=True)
        check_contact_fields(c, env)

    def stiffness_problem(self, env, scenario_dir):
        return None

    def stiffness_estimate(self, env, fmu_path=None):
        return env.contact_stiffness_N_per_m, "environment.contact_stiffness_N_per_m"

    def contact_normal_W(self, env):
        return np.asarray(env.normal, dtype=float) / np.linalg.norm(env.normal)

    def add_to_plant(self, env, *, plant, scene_graph, X_WT0, arm_info):
        return AddWall(plant=plant, scene_graph=scene_graph, config=env, X_WT0=X_WT0,
                       **tool_names(arm_info))

    def add_contact_monitor(self, env, *, builder, plant, environment):
        return ContactMonitor(environment.AddContactForceMonitor(builder=builder, plant=plant))

    def health_geometry(self, env, station, *, scenario_dir=None, default_travel_m=0.03):
        return surface_geometry(env, station, travel_m=float(env.size_m[2]))


KIND = register(WallKind())
