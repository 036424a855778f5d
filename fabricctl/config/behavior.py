"""Schema of behaviour files: named layers of terms, the objective, and the execution law.

fabric: geometric            # or lagrangian: the fabric kind of every term unless a term says otherwise
layers:
  - layer1_navigation.yaml   # a layer file (path relative to this file), or an inline layer:
  - name: obstacles
    terms:
      - {name: obstacle, type: circle_repulsion, params: {k_b: 20}}
objective: {name: goal, type: attraction, params: {k: 10}}
execution: {law: speed_control, v_d: 2.0}
disable: [obstacle]          # terms or layers switched off by name
overrides: {goal: {k: 12}}   # parameters overridden by term name
tune:                        # what `fabricctl tune` searches (key paths as for --set), unless --param is given
  params: {overrides.goal.k: {low: 5, high: 60, log: true}}
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from fabricctl.config.source import FiniteFloat, StrictModel

Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$")]


class TermConfig(StrictModel):
    name: Name = Field(description="unique name of the term (used by disable/overrides and reports)")
    type: str = Field(description="term type from the registry (`fabricctl schema` lists them)")
    role: Literal["geometry", "forcing"] | None = Field(None, description="channel of the policy; type default")
    form: Literal["geometric", "lagrangian"] | None = Field(None, description="fabric form; the file's `fabric`")
    enabled: bool = True
    params: dict[str, Any] = Field(default_factory=dict, description="constants of the term type")


class LayerConfig(StrictModel):
    name: Name
    description: str | None = None
    enabled: bool = True
    terms: list[TermConfig] = Field(min_length=1)


class SpeedControlConfig(StrictModel):
    """Speed control of Sec. V / VII-C on the execution energy ``L_ex = ½‖ẋ‖²`` of ``frame``."""

    law: Literal["speed_control"]
    v_d: FiniteFloat = Field(gt=0, le=100, description="desired execution speed")
    frame: str | None = Field(None, description="execution space: a robot frame, or the system point/root")
    alpha_eta: FiniteFloat = Field(4.0, ge=0, le=1e3, description="rate of the η switch (Eq. 9)")
    alpha_shift: FiniteFloat = Field(0.0, ge=-100, le=100, description="offset of the η switch (Eq. 9)")
    B: FiniteFloat = Field(6.0, ge=0, le=1e4, description="damping near the target")
    B_low: FiniteFloat = Field(0.01, gt=0, le=1e4, description="baseline damping B̲ > 0")
    alpha_beta: FiniteFloat = Field(10.0, ge=0, le=1e3, description="rate of the damping switch s_β (Eq. 8)")
    r: FiniteFloat = Field(0.3, gt=0, le=100, description="radius where s_β is half on (Eq. 8)")
    k_boost: FiniteFloat = Field(0.0, ge=0, le=1e4, description="boost gain k of α_boost")
    eps: FiniteFloat = Field(1e-3, gt=0, le=10, description="ε of α_boost")
    boost_max: float = Field(float("inf"), gt=0, description="cap on α_boost (1/s); unbounded if omitted")
    brake_horizon: FiniteFloat = Field(
        0.0, ge=0, le=10, description="τ (s): s_β switches on τ‖ẋ‖ farther out (the braking distance at damping 1/τ)"
    )


class DampingConfig(StrictModel):
    """Basic damping ``q̈ = π_f + (α_Le − β) q̇``."""

    law: Literal["damping"]
    beta: FiniteFloat = Field(gt=0, le=1e4, description="damping coefficient β")


class EnergizedConfig(StrictModel):
    """The unforced energized geometry ``q̈ = π₀ + α_Le q̇`` (no objective force, no damping)."""

    law: Literal["energized"]


Execution = Annotated[SpeedControlConfig | DampingConfig | EnergizedConfig, Field(discriminator="law")]


class TuneRange(StrictModel):
    """The range `fabricctl tune` searches for one key path: uniform on [low, high], or log-uniform."""

    low: FiniteFloat
    high: FiniteFloat
    log: bool = Field(False, description="sample log-uniformly (low > 0)")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.low < self.high:
            raise ValueError(f"low {self.low:g} must be below high {self.high:g}")
        if self.log and self.low <= 0:
            raise ValueError(f"a log range needs low > 0, got {self.low:g}")
        return self


class TuneConfig(StrictModel):
    """Tunable constants of the behaviour, for `fabricctl tune` (its --param options replace them)."""

    params: dict[str, TuneRange] = Field(
        min_length=1, description="key path (as for --set, e.g. overrides.goal.k) -> range"
    )


class BehaviorConfig(StrictModel):
    name: str | None = None
    description: str | None = None
    fabric: Literal["geometric", "lagrangian"] = "geometric"
    layers: list[LayerConfig | str] = Field(default_factory=list, description="inline layers or layer files")
    objective: TermConfig | None = None
    execution: Execution | None = None
    disable: list[str] = Field(default_factory=list, description="term or layer names switched off")
    overrides: dict[str, dict[str, Any]] = Field(default_factory=dict, description="params by term name")
    tune: TuneConfig | None = Field(None, description="constants `fabricctl tune` searches, with their ranges")


class LayerFile(StrictModel):
    """A layer file: one layer, composable into behaviour files."""

    name: Name
    description: str | None = None
    terms: list[TermConfig] = Field(min_length=1)
