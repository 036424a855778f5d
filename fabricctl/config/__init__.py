"""YAML configuration loading with exact error positions, generic over pydantic models.

Typical use::

    from fabricctl.config import ConfigError, load_source, validate, with_overrides

    src = with_overrides(load_source("behaviors/reach.yaml"), cli_sets)   # --set k.path=value
    behaviour = validate(src, BehaviourFile)                               # raises ConfigError

``str(ConfigError)`` renders ``FILE:LINE:COL: key.path: message`` lines with ``  hint: ...`` lines.
"""

from .errors import (
    ConfigError,
    Issue,
    IssueCollector,
    KeyPath,
    KeyPathSyntaxError,
    format_keypath,
    parse_keypath,
    suggest,
    unknown_name_hint,
)
from .overrides import apply_overrides, parse_set, with_overrides
from .source import (
    FiniteFloat,
    PositionLoader,
    Source,
    StrictModel,
    issues_from_validation_error,
    load_source,
    validate,
)

__all__ = [
    "ConfigError",
    "FiniteFloat",
    "Issue",
    "IssueCollector",
    "KeyPath",
    "KeyPathSyntaxError",
    "PositionLoader",
    "Source",
    "StrictModel",
    "apply_overrides",
    "format_keypath",
    "issues_from_validation_error",
    "load_source",
    "parse_keypath",
    "parse_set",
    "suggest",
    "unknown_name_hint",
    "validate",
    "with_overrides",
]
