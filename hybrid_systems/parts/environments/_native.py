"""What the native (Drake-contact) environment kinds share: the contact fields'
rules, the tool body the contact is made with and the health checks' geometry."""

import numpy as np

from hybrid_systems.parts.kinds import EnvironmentGeometry

__all__ = ["check_contact_fields", "tool_names", "surface_geometry"]


def check_contact_fields(c, env):
    """The contact fields of a native environment (``c`` prefixed ``environment``)."""
    c.number("contact_stiffness_N_per_m", env.contact_stiffness_N_per_m, low=0.0,
             low_open=True)
    c.number("contact_damping_N_s_per_m", env.contact_damping_N_s_per_m, low=0.0)
    c.number("friction_coefficient", env.friction_coefficient, low=0.0)


def tool_names(arm_info) -> dict:
    """The tool body the environment touches: a SerialArm's TCP body; the YuMi's default."""
    return {} if arm_info is None else {"tool_body_name": arm_info.tool_body_name}


def surface_geometry(env, station, *, travel_m, spring_stiffness_N_per_m=None):
    """The health checks' geometry of a native environment: the surface point and
    outward normal of its system in the station (``station.systems["environment"]``),
    the config's contact stiffness and damping, and what the kind adds (its travel,
    a spring behind the surface)."""
    system = station.systems.get("environment")
    return EnvironmentGeometry(
        into_W=-np.asarray(system.surface_normal_W, float),
        surface_W=np.asarray(system.surface_position_W, float),
        contact_stiffness_N_per_m=env.contact_stiffness_N_per_m,
        contact_damping_N_s_per_m=env.contact_damping_N_s_per_m,
        spring_stiffness_N_per_m=spring_stiffness_N_per_m, travel_m=travel_m)
