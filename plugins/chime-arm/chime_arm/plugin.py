"""Registers the arm with CHIME (entry point ``arm`` in group ``chime``)."""

from chime_arm.environment import ArmEnvironment, ArmParams
from chime_core.hookspecs import hookimpl


@hookimpl
def chime_register(registry):
    registry.add("environment", "arm", ArmEnvironment, params=ArmParams)
