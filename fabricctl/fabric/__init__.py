"""Fabric core: spec algebra, Finsler energies, energization, transform tree, execution laws, integrators."""

from fabricctl.fabric.energy import bending_term, energization, isotropic_energy
from fabricctl.fabric.execution import BasicDamping, EnergizedGeometry, ExecutionLaw, SpeedControl, resolve
from fabricctl.fabric.fabric import Fabric
from fabricctl.fabric.integrators import INTEGRATORS, euler, rk4
from fabricctl.fabric.spec import Spec
from fabricctl.fabric.tree import Channels, TaskMap, Term, TransformTree

__all__ = [
    "INTEGRATORS",
    "BasicDamping",
    "Channels",
    "EnergizedGeometry",
    "ExecutionLaw",
    "Fabric",
    "SpeedControl",
    "Spec",
    "TaskMap",
    "Term",
    "TransformTree",
    "bending_term",
    "energization",
    "euler",
    "isotropic_energy",
    "resolve",
    "rk4",
]
