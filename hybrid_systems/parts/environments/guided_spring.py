"""The ``!GuidedSpring`` kind: the paper's plate on a prismatic guide, held by a spring.

The Drake model is ``environments.native.AddGuidedSpring``; this module holds
what the rest of the package asks of it: the field rules, the stiffness
estimate (the spring in series with the contact), the force it can give
(K_e x travel before the end stop), its Add steps and its geometry for the
health checks.
"""

import numpy as np

from hybrid_systems.config import GuidedSpring
from hybrid_systems.environments.native import AddGuideAxisContactForce, AddGuidedSpring
from hybrid_systems.errors import ConfigError
from hybrid_systems.fmu_build import ensure_fmu
from hybrid_systems.parts.environments._native import (check_contact_fields, surface_geometry,
                                                      tool_names)
from hybrid_systems.parts.kinds import ContactMonitor, EnvironmentKind
from hybrid_systems.part_registry import register

__all__ = ["GuidedSpringKind", "KIND", "series_stiffness"]


def series_stiffness(values):
    """Springs in series: k1 k2 / (k1 + k2), folded over the list."""
    total = float(values[0])
    for value in values[1:]:
        total = total * value / (total + value)
    return total


class GuidedSpringKind(EnvironmentKind):
    config = GuidedSpring
    touches_tool_tip = True
    reduced_model = True

    def validate(self, env, scenario, c, scenario_dir):
        c.number("stiffness_N_per_m", env.stiffness_N_per_m, low=0.0, low_open=True)
        c.number("plate_mass_kg", env.plate_mass_kg, low=0.0, low_open=True)
        c.number("guide_damping_N_s_per_m", env.guide_damping_N_s_per_m, low=0.0)
        c.number("travel_m", env.travel_m, low=0.0, low_open=True)
        c.vector("surface_position_m", env.surface_position_m, length=3, allow_none=True)
        c.number("gap_m", env.gap_m, low=0.0, low_open=True)
        c.vector("plate_size_m", env.plate_size_m, length=3, low=0.0, low_open=True)
        check_contact_fields(c, env)

    def stiffness_problem(self, env, scenario_dir):
        return None

    def stiffness_estimate(self, env, fmu_path=None):
        return (series_stiffness([env.stiffness_N_per_m, env.contact_stiffness_N_per_m]),
                "environment (guided spring in series with the contact)")

    def contact_normal_W(self, env):
        return np.array([0.0, 0.0, 1.0])

    def desired_force_problem(self, env, f_d):
        limit = env.stiffness_N_per_m * env.travel_m
        if abs(f_d) <= limit:
            return None
        return (f"{f_d!r} N is more than the guided spring can give: environment."
                f"stiffness_N_per_m x travel_m = {env.stiffness_N_per_m:g} N/m x "
                f"{env.travel_m:g} m = {limit:g} N before the plate reaches its end stop")

    def add_to_plant(self, env, *, plant, scene_graph, X_WT0, arm_info):
        return AddGuidedSpring(plant=plant, scene_graph=scene_graph, config=env, X_WT0=X_WT0,
                               **tool_names(arm_info))

    def add_contact_monitor(self, env, *, builder, plant, environment):
        if env.friction_coefficient == 0.0:
            # Frictionless: the force is the guide joint's constraint force (C++ only).
            return ContactMonitor(AddGuideAxisContactForce(builder=builder, plant=plant,
                                                           environment=environment))
        return ContactMonitor(environment.AddContactForceMonitor(builder=builder, plant=plant))

    def health_geometry(self, env, station, *, scenario_dir=None, default_travel_m=0.03):
        return surface_geometry(env, station, travel_m=env.travel_m,
                                spring_stiffness_N_per_m=env.stiffness_N_per_m)

    def tool_coordinate(self, env, p_WT0):
        """a = -z, the plate surface gap_m below the TCP (its default placement; a
        surface_position_m is honoured along z)."""
        a = np.array([0.0, 0.0, -1.0])
        if env.surface_position_m is not None:
            return a, float(a @ np.asarray(env.surface_position_m, float))
        return a, float(a @ np.asarray(p_WT0, float)) + env.gap_m

    def cosimulation_fmu(self, env, *, fmi_version, plant_step_s):
        """Our GuidedSpring FMU, with the native guided spring's physics (1-D: no friction)."""
        if env.friction_coefficient != 0.0:
            raise ConfigError("the GuidedSpring FMU is one-dimensional: no friction",
                              field="environment.friction_coefficient",
                              value=env.friction_coefficient, allowed=[0.0])
        return ensure_fmu("GuidedSpring", fmi_version), {
            "spring_stiffness": env.stiffness_N_per_m, "plate_mass": env.plate_mass_kg,
            "guide_damping": env.guide_damping_N_s_per_m, "travel": env.travel_m,
            "contact_stiffness": env.contact_stiffness_N_per_m,
            "contact_damping": env.contact_damping_N_s_per_m}, plant_step_s, None


KIND = register(GuidedSpringKind())
