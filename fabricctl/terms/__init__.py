"""The term library: every type a behaviour file's ``type:`` may name, registered by name."""

from fabricctl.terms import attraction, default_configuration, limits, repulsion  # noqa: F401  (registration)
from fabricctl.terms.base import REGISTRY, BuildContext, Placement, TermType

__all__ = ["REGISTRY", "BuildContext", "Placement", "TermType"]
