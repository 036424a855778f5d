"""The term library: every type a behaviour file's ``type:`` may name, registered by name."""

from fabricctl.terms import (  # noqa: F401  (registration)
    approach,
    attraction,
    collision,
    cubby,
    default_configuration,
    goal_bearing,
    limits,
    orientation,
    planned_path,
    repulsion,
    self_collision,
)
from fabricctl.terms.base import REGISTRY, BuildContext, Placement, TermType

__all__ = ["REGISTRY", "BuildContext", "Placement", "TermType"]
