"""What the native (Drake-contact) environment kinds share: the contact fields'
rules and the tool body the contact is made with."""

__all__ = ["check_contact_fields", "tool_names"]


def check_contact_fields(c, env):
    """The contact fields of a native environment (``c`` prefixed ``environment``)."""
    c.number("contact_stiffness_N_per_m", env.contact_stiffness_N_per_m, low=0.0,
             low_open=True)
    c.number("contact_damping_N_s_per_m", env.contact_damping_N_s_per_m, low=0.0)
    c.number("friction_coefficient", env.friction_coefficient, low=0.0)


def tool_names(arm_info) -> dict:
    """The tool body the environment touches: a SerialArm's TCP body; the YuMi's default."""
    return {} if arm_info is None else {"tool_body_name": arm_info.tool_body_name}
