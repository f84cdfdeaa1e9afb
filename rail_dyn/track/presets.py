"""Preset tracks (DATA.md "Tracks", seed Article I Table 2): ``TRACKS = {name: (factory, desc)}``.

:func:`rail_dyn.presets.track` delegates here.
"""

from __future__ import annotations

from collections.abc import Callable

from .models import EulerBernoulliTrack, Model2Track, Model3Track

TRACKS: dict[str, tuple[Callable[[], object], str]] = {
    "model1": (EulerBernoulliTrack,
               "Model 1: one Euler–Bernoulli beam, EI = 80e6 N·m², 18 270 kg/m, width 9 m, "
               "α = 0.01 (Article I Table 2)"),
    "model2": (Model2Track,
               "Model 2: UIC60 rail — sleepers every 0.67 m — Timoshenko embankment (EI = 80e6 "
               "N·m²) — ground springs (Article I Table 2)"),
    "model3": (Model3Track,
               "Model 3: UIC60 rail — sleepers — plane-stress embankment 1.4 m high, 5.5 m top, "
               "9 m bottom (Article I Table 2)"),
}

__all__ = ["TRACKS"]
