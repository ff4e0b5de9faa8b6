"""chime-arm: a planar N-joint arm for CHIME, and the template for third-party plugins."""

from chime_arm.environment import ArmEnvironment, ArmParams, hand_position, link_lengths

__all__ = ["ArmEnvironment", "ArmParams", "hand_position", "link_lengths"]
