"""The one registry of track models (COORD interface 1; replaces ``track/presets.py``).

``TRACK_MODELS`` maps a model key (``"model1"``, ``"model2"``, ``"model3"``) to a
:class:`TrackModel`: its engine class, a short label for menus and a description of the preset
(DATA.md "Tracks", seed Article I Table 2: the class defaults *are* the presets). The scenario
parser, the CLI, :mod:`rail_dyn.presets` and the dashboard all read this table; field units,
labels and bounds come from :func:`rail_dyn.track.fields.field_info`.

>>> track_model("model1").cls.__name__
'EulerBernoulliTrack'
>>> model_key(track_model("model3").build())
'model3'
>>> sorted(TRACK_MODELS)
['model1', 'model2', 'model3']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .fields import FieldInfo, field_info
from .models import EulerBernoulliTrack, Model2Track, Model3Track, TrackInputError

__all__ = ["TrackModel", "TRACK_MODELS", "track_model", "model_key"]


@dataclass(frozen=True)
class TrackModel:
    """One registered track model: ``key``, engine class ``cls``, menu ``label``, preset
    ``description``."""

    key: str
    cls: type
    label: str
    description: str

    @property
    def fields(self) -> dict[str, FieldInfo]:
        """Field name → :class:`~rail_dyn.track.fields.FieldInfo`, in declaration order."""
        return field_info(self.cls)

    def build(self, **params: Any) -> Any:
        """An instance of :attr:`cls` (class defaults = the DATA.md preset, SI overrides)."""
        return self.cls(**params)


TRACK_MODELS: dict[str, TrackModel] = {m.key: m for m in (
    TrackModel("model1", EulerBernoulliTrack, "Model 1 — Euler–Bernoulli beam",
               "Model 1: one Euler–Bernoulli beam, EI = 80e6 N·m², 18 270 kg/m, width 9 m, "
               "α = 0.01 (Article I Table 2)"),
    TrackModel("model2", Model2Track, "Model 2 — rail, sleepers, Timoshenko embankment",
               "Model 2: UIC60 rail — sleepers every 0.67 m — Timoshenko embankment (EI = 80e6 "
               "N·m²) — ground springs (Article I Table 2)"),
    TrackModel("model3", Model3Track, "Model 3 — rail, sleepers, continuum embankment",
               "Model 3: UIC60 rail — sleepers — plane-stress embankment 1.4 m high, 5.5 m top, "
               "9 m bottom (Article I Table 2)"),
)}


def track_model(key: str) -> TrackModel:
    """The registered model ``key``; an unknown key raises ``TrackInputError(field="model")``."""
    try:
        return TRACK_MODELS[key]
    except (KeyError, TypeError):
        raise TrackInputError(f"unknown track model {key!r}; choose one of "
                              f"{sorted(TRACK_MODELS)}", field="model") from None


def model_key(track: Any) -> str:
    """The registry key of a track object (``"model1"`` for an ``EulerBernoulliTrack``, …)."""
    for m in TRACK_MODELS.values():
        if type(track) is m.cls:
            return m.key
    raise TrackInputError(f"{type(track).__name__} is not a registered track model",
                          field="model")
