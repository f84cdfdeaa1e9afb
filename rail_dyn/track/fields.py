"""Metadata on the fields of the track dataclasses: unit, label, bounds, kind (COORD interface 1).

Every field of :class:`~rail_dyn.track.models.EulerBernoulliTrack`, ``Model2Track`` and
``Model3Track`` is declared with :func:`track_field`, which stores a :class:`FieldInfo` under the
``"rail_dyn"`` key of the dataclass field's metadata. Everything that needs to know what a field
*is* reads it from here — the models' own validation, the scenario parser, the CLI, the
dashboard's forms and :func:`rail_dyn.solvers.moving.track_is_undamped` — so that no caller
guesses a unit from a name suffix or a loss factor from the word "loss".

>>> from rail_dyn.track.models import EulerBernoulliTrack
>>> info = field_info(EulerBernoulliTrack)
>>> list(info)[:4]
['EI', 'mass', 'width', 'loss']
>>> info["EI"].unit, info["loss"].loss_factor
('N·m²', True)
>>> info["EI"].coerce(8e7)
80000000.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["FieldInfo", "track_field", "field_info", "METADATA_KEY", "POSITIVE"]

METADATA_KEY = "rail_dyn"
"""Key of the :class:`FieldInfo` in a dataclass field's ``metadata`` mapping."""

POSITIVE: dict[str, Any] = {"bounds": (0.0, None), "inclusive_bounds": (False, True)}
"""Keyword arguments of :func:`track_field` for a strictly positive quantity (> 0)."""


@dataclass(frozen=True)
class FieldInfo:
    """What one track field is.

    ``unit``: SI unit of the stored value ("N·m²", "kg/m", "–"); ``label``: short widget label;
    ``bounds``: (lower, upper), None = unbounded, inclusive unless ``inclusive_bounds`` says
    otherwise (the same convention as ``param.Number``); ``loss_factor``: a hysteretic loss
    factor α (K(1 + iα sign ω)); ``integer``: an integer count; ``optional``: None is allowed;
    ``softbounds``: the range a widget offers by default (typical engineering values), not a
    validity limit; ``doc``: one sentence for a tooltip.
    """

    unit: str
    label: str
    bounds: tuple[float | None, float | None] = (0.0, None)
    loss_factor: bool = False
    integer: bool = False
    optional: bool = False
    doc: str = ""
    inclusive_bounds: tuple[bool, bool] = (True, True)
    softbounds: tuple[float | None, float | None] | None = None

    def describe_bounds(self) -> str:
        """The valid range in words, e.g. ``"> 0"``, ``"in [0, 0.5)"``."""
        lo, hi = self.bounds
        lo_in, hi_in = self.inclusive_bounds
        if lo is not None and hi is not None:
            return f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
        if lo is not None:
            return f"{'>=' if lo_in else '>'} {lo:g}"
        if hi is not None:
            return f"{'<=' if hi_in else '<'} {hi:g}"
        return "any finite number"

    def coerce(self, value: Any) -> float | int | None:
        """``value`` as the field's type (float, int or None), checked against the bounds.

        Raises ``ValueError`` whose message says what is wrong (the caller adds the field name).
        """
        if value is None:
            if self.optional:
                return None
            raise ValueError("must be a number, got None")
        if isinstance(value, bool | np.bool_):
            raise ValueError(f"must be a number, got {value!r}")
        if self.integer:
            if not isinstance(value, int | np.integer):
                raise ValueError(f"must be an integer, got {value!r}")
            x: float | int = int(value)
        else:
            try:
                x = float(value)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(f"must be a number, got {value!r}") from None
            if not math.isfinite(x):
                raise ValueError(f"must be finite, got {x}")
        lo, hi = self.bounds
        lo_in, hi_in = self.inclusive_bounds
        if (lo is not None and (x < lo or (x == lo and not lo_in))) or (
                hi is not None and (x > hi or (x == hi and not hi_in))):
            raise ValueError(f"must be {self.describe_bounds()}, got {x!r}")
        return x


def track_field(default: Any, **info: Any) -> Any:
    """A dataclass field with ``default`` and a :class:`FieldInfo` built from ``info``.

    (Typed ``Any`` so that ``EI: float = track_field(80e6, ...)`` type-checks, as with
    :func:`dataclasses.field`.)
    """
    return dataclasses.field(default=default, metadata={METADATA_KEY: FieldInfo(**info)})


def field_info(cls_or_obj: Any) -> dict[str, FieldInfo]:
    """Field name → :class:`FieldInfo` of a track dataclass (class or instance), in field order.

    Raises ``TypeError`` for an object that is not a dataclass, and for a dataclass field
    declared without :func:`track_field` (every track field must say what it is).
    """
    if not dataclasses.is_dataclass(cls_or_obj):
        raise TypeError(f"{cls_or_obj!r} is not a track dataclass")
    out: dict[str, FieldInfo] = {}
    for f in dataclasses.fields(cls_or_obj):
        if not f.init:
            continue
        try:
            out[f.name] = f.metadata[METADATA_KEY]
        except KeyError:
            name = getattr(cls_or_obj, "__name__", type(cls_or_obj).__name__)
            raise TypeError(f"field {f.name!r} of {name} has no track_field metadata") from None
    return out
