"""Track–embankment models (DESIGN §2.2): Model 1, 2 and 3, element matrices, presets.

``EulerBernoulliTrack`` (Model 1), ``Model2Track``, ``Model3Track`` are frozen dataclasses
(SI units, defaults = DATA.md Table 2); each has ``bottom_width``, ``bell_sigma`` and the
wavenumber form ``rail_receptance(kx, omega, soil)`` used by the moving solver. Element matrices
are in :mod:`rail_dyn.track.elements`, finite-track assembly in :mod:`rail_dyn.track.assembly`.
"""

from .models import EulerBernoulliTrack, Model2Track, Model3Track, TrackInputError

__all__ = ["EulerBernoulliTrack", "Model2Track", "Model3Track", "TrackInputError"]
