"""A Winkler spring bed: the soil stand-in for teaching and closed-form verification."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .layers import SoilInputError


@dataclass(frozen=True)
class WinklerFoundation:
    """Continuous springs under the track, ``k`` in N/m² (force per metre of track per metre of
    deflection). Frequency- and wavenumber-independent: it has no waves, hence no soil critical
    speed — only the beam-on-springs one, v_cr = (4kEI/m²)^{1/4}."""

    k: float

    def __post_init__(self) -> None:
        try:
            k = float(self.k)
        except (TypeError, ValueError):
            raise SoilInputError(f"must be a number, got {self.k!r}", field="k") from None
        if not math.isfinite(k) or k <= 0:
            raise SoilInputError(f"spring stiffness must be finite and > 0 N/m², got {k}",
                                 field="k")
        object.__setattr__(self, "k", k)
