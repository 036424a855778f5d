"""Term types: the registry a YAML ``type:`` names, and the build context they place terms with."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from fabricctl.fabric.tree import TaskMap
from fabricctl.terms.fabric_term import FabricTerm, Form, Role


class Params(BaseModel):
    """Base of every term type's parameter model: unknown keys are errors, NaN/inf rejected."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class EscapeParams(Params):
    """The escape of a barrier term: ``ψ = ½ k min(x, 0)²`` with metric ``c min(x, 0)²`` on its distances, a forcing
    term that moves a start inside the margin out of it (``shapes.escape``)."""

    escape_k: float = Field(
        0.0,
        ge=0,
        le=1e6,
        description="gain (1/s²) of the escape potential ψ = ½ k min(x, 0)² that moves a distance x out of the margin "
        "it starts in (a forcing term, zero outside the margin); 0: off",
    )


class BuildContext(Protocol):
    """What a term type may ask of the system and scene it is compiled for."""

    nq: int

    def point_space(self, frame: str | None) -> str:
        """Space holding the position of ``frame`` (the root for a point system)."""

    def add_space(self, name: str, parent: str, task_map: TaskMap) -> str:
        """Add a space under ``parent`` unless one of that name exists; returns its name."""

    def goal(self) -> np.ndarray:
        """The problem's target position."""

    def goal_frame(self) -> str | None:
        """The frame of a pose target (``None`` for a position target)."""

    def circles(self) -> list[tuple[np.ndarray, float]]:
        """Circular/spherical obstacles ``(centre, radius)``."""

    def collision_points(self) -> list[str | None]:
        """Frames of the designated collision points (``[None]``, the point itself, for a point system)."""

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits."""

    def on_goal(self, writer: Callable[[np.ndarray, np.ndarray | None], None], *changes: object) -> None:
        """Register ``writer(p*, R*)``: it rewrites, in place, the parameters a term derived from the goal, those of
        the maps and terms ``changes`` (every one it changes: the flat plan re-reads those and no others)."""


@dataclass(frozen=True)
class Placement:
    space: str
    term: FabricTerm


class TermType(ABC):
    """A named kind of fabric term: which task maps it lives on and which metric and potential it uses."""

    name: ClassVar[str]
    Params: ClassVar[type[Params]]
    role: ClassVar[Role] = "geometry"

    @abstractmethod
    def place(self, p: Params, ctx: BuildContext, term: str, layer: str, role: Role, form: Form) -> list[Placement]:
        """Create the task spaces the term needs and the term instances on them."""


REGISTRY: dict[str, type[TermType]] = {}


def register(cls: type[TermType]) -> type[TermType]:
    REGISTRY[cls.name] = cls
    return cls
