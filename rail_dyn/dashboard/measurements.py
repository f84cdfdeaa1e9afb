"""A user's own measured track-displacement trace, read from an uploaded CSV (no Panel).

Format (one header line, then one row per sample; ``#`` starts a comment line; comma,
semicolon or tab separated)::

    x_m, w_mm            # distance (m) and displacement (mm, upward +), or
    t_s, w_mm            # time (s) at a fixed sensor and displacement

Recognised column names (case-insensitive): distance ``x``, ``x_m``, ``distance``,
``distance_m``, ``x_prime``, ``x_prime_m``; time ``t``, ``t_s``, ``time``, ``time_s``;
displacement ``w``, ``u``, ``displacement`` (mm unless the name ends in ``_m``: ``w_m``,
``u_m``, ``displacement_m``; ``_mm`` is mm).

Everything is turned into the Live tab's train frame: x′ (m) with the leading axle at 0 and the
train moving towards +x, so the axles behind it are at x′ < 0.

- Distances: ``distance_sign="train_frame"`` takes them as x′; ``"behind_positive"`` (as the
  digitised Ledsgaard files store them: axles behind the first at x > 0) gives x′ = −x.
- Times at a fixed sensor: the leading axle passes the sensor at t = 0, and a point at time t is
  a distance v·t behind it: x′ = −v·t (v the line speed in m/s).

Errors raise :class:`MeasurementFileError` naming the line (1-based, as an editor counts) and
the column. Files over :data:`MAX_BYTES` are refused before parsing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import ms_to_kmh

MAX_BYTES = 1_000_000
"""Largest accepted upload, bytes (1 MB): ample for 20 000 samples, small for the websocket."""

DISTANCE_NAMES = ("x", "x_m", "distance", "distance_m", "x_prime", "x_prime_m")
TIME_NAMES = ("t", "t_s", "time", "time_s")
DISPLACEMENT_MM = ("w", "u", "displacement", "w_mm", "u_mm", "displacement_mm")
DISPLACEMENT_M = ("w_m", "u_m", "displacement_m")
DISTANCE_SIGNS = ("train_frame", "behind_positive")


class MeasurementFileError(ValueError):
    """An uploaded measurement file that cannot be read; ``line`` (1-based) and ``column``
    (1-based) locate the problem when there is one place to point at."""

    def __init__(self, reason: str, *, line: int | None = None, column: int | None = None,
                 column_name: str | None = None):
        where = []
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column}" + (f" ({column_name})" if column_name else ""))
        super().__init__((", ".join(where) + ": " if where else "") + reason)
        self.reason, self.line, self.column = reason, line, column


@dataclass(frozen=True)
class MeasuredTrace:
    """A measured trace in the train frame: ``x_prime`` (m, sorted ascending), displacement
    ``w_mm`` (mm, upward +); ``source`` says how x′ was obtained (for the legend)."""

    x_prime: np.ndarray
    w_mm: np.ndarray
    name: str
    source: str

    @property
    def label(self) -> str:
        """Legend label: the file name and the conversion used."""
        return f"{self.name} ({self.source})"


def _split(line: str, sep: str | None) -> list[str]:
    return [c.strip() for c in (line.split(sep) if sep else line.split())]


def _separator(header: str) -> str | None:
    for sep in (",", ";", "\t"):
        if sep in header:
            return sep
    return None  # whitespace


def parse_measured_trace(data: bytes | str, *, name: str = "upload",
                         speed: float | None = None,
                         distance_sign: str = "train_frame") -> MeasuredTrace:
    """Read a measured trace (see the module docstring) into the train frame.

    data : the file's bytes (UTF-8) or text; at most :data:`MAX_BYTES`.
    speed : the line speed, m/s — needed (> 0) when the file gives time instead of distance.
    distance_sign : "train_frame" or "behind_positive" (distance files only).
    """
    if distance_sign not in DISTANCE_SIGNS:
        raise ValueError(f"distance_sign must be one of {DISTANCE_SIGNS}, got {distance_sign!r}")
    size = len(data.encode("utf-8") if isinstance(data, str) else data)
    if size > MAX_BYTES:
        raise MeasurementFileError(f"the file is {size / 1e6:.1f} MB; the limit is "
                                   f"{MAX_BYTES / 1e6:.0f} MB")
    if isinstance(data, bytes):
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as err:
            line = data[:err.start].count(b"\n") + 1
            raise MeasurementFileError("not UTF-8 text (save the file as UTF-8 CSV)",
                                       line=line) from None
    else:
        text = data
    rows = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise MeasurementFileError("the file is empty: give a header line and rows")
    head_no, head = rows[0]
    sep = _separator(head)
    names = [c.lower() for c in _split(head, sep)]
    if len(names) != 2:
        raise MeasurementFileError(f"the header needs 2 columns (distance or time, "
                                   f"displacement), got {len(names)}: {head.strip()!r}",
                                   line=head_no)
    first, second = names
    if first in DISTANCE_NAMES:
        kind = "distance"
    elif first in TIME_NAMES:
        kind = "time"
    else:
        raise MeasurementFileError(f"unknown name {first!r}: use one of "
                                   f"{', '.join(DISTANCE_NAMES + TIME_NAMES)}",
                                   line=head_no, column=1)
    if second in DISPLACEMENT_MM:
        to_mm = 1.0
    elif second in DISPLACEMENT_M:
        to_mm = 1e3
    else:
        raise MeasurementFileError(f"unknown name {second!r}: use one of "
                                   f"{', '.join(DISPLACEMENT_MM + DISPLACEMENT_M)}",
                                   line=head_no, column=2)
    if kind == "time" and not (speed is not None and math.isfinite(speed) and speed > 0):
        raise MeasurementFileError("a time column needs the line speed (> 0) to turn time into "
                                   "distance behind the leading axle", line=head_no, column=1)
    values = np.empty((len(rows) - 1, 2))
    for r, (line_no, line) in enumerate(rows[1:]):
        cells = _split(line, sep)
        if len(cells) != 2:
            raise MeasurementFileError(f"expected 2 values, got {len(cells)}: {line.strip()!r}",
                                       line=line_no)
        for c, cell in enumerate(cells):
            try:
                v = float(cell)
            except ValueError:
                raise MeasurementFileError(f"{cell!r} is not a number", line=line_no,
                                           column=c + 1, column_name=names[c]) from None
            if not math.isfinite(v):
                raise MeasurementFileError(f"{cell!r} is not a finite number", line=line_no,
                                           column=c + 1, column_name=names[c])
            values[r, c] = v
    if values.shape[0] < 2:
        raise MeasurementFileError("need at least 2 rows of data")
    if kind == "time":
        x_prime = -speed * values[:, 0]
        source = f"time × {ms_to_kmh(speed):.0f} km/h"
    elif distance_sign == "behind_positive":
        x_prime = -values[:, 0]
        source = "distance, sign flipped"
    else:
        x_prime = values[:, 0]
        source = "distance"
    order = np.argsort(x_prime, kind="stable")
    return MeasuredTrace(x_prime[order], values[order, 1] * to_mm, name, source)


__all__ = ["MAX_BYTES", "MeasuredTrace", "MeasurementFileError", "parse_measured_trace"]
