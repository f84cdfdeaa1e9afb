"""Unit conversions used at the edges (widgets, labels, CLI, reports). SI everywhere inside."""

from __future__ import annotations

import numpy as np

KMH_PER_MS = 3.6


def kmh_to_ms(v_kmh):
    """Speed in km/h → m/s."""
    return np.asarray(v_kmh, dtype=float) / KMH_PER_MS if np.ndim(v_kmh) else v_kmh / KMH_PER_MS


def ms_to_kmh(v_ms):
    """Speed in m/s → km/h."""
    return np.asarray(v_ms, dtype=float) * KMH_PER_MS if np.ndim(v_ms) else v_ms * KMH_PER_MS
