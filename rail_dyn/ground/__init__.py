"""Ground vibration off the track (issue 12): the vertical surface field around a moving train,
receiver histories and vibration measures. Physics only — the HoloViews plots are in
:mod:`rail_dyn.ground.plots` (imported only when used)."""

from __future__ import annotations

from .field import (
    GroundInputError,
    GroundResponse,
    ReceiverHistory,
    ground_response,
    mach_angle,
    mach_angles,
)

__all__ = ["GroundInputError", "GroundResponse", "ReceiverHistory", "ground_response",
           "mach_angle",
           "mach_angles"]
