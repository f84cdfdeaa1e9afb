"""Trains as rows of constant vertical axle loads, and the X2000 test-train presets.

A :class:`Train` is a list of (position, load) pairs (DESIGN §2.3):

- ``positions`` (m) are measured from the first axle *backwards along the train*: axle ``i``
  sits at ``x_front − positions[i]``; the first position is normally 0 and they are sorted
  ascending.
- ``loads`` (N) are positive numbers meaning **downward** forces.

The X2000 test train (engine + 4 cars, Madshus & Kaynia 2000; DATA.md "Train") is available as
axle loads, as bogie loads (each consecutive pair summed at its midpoint) and as a single load
(the leading bogie, 362 kN).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .units import kn_to_n, n_to_kn

__all__ = ["Train", "TrainInputError", "x2000", "X2000_POSITIONS", "X2000_LOADS_KN"]

# DATA.md, X2000 test train: axle positions from the first axle (m) and axle loads (kN).
X2000_POSITIONS = (0.0, 2.9, 9.5, 12.4, 16.5, 19.4, 34.2, 37.1, 41.2, 44.1,
                   58.9, 61.8, 65.9, 68.8, 83.6, 86.5, 90.6, 93.5, 105.1, 108.0)
X2000_LOADS_KN = (181, 181, 180, 180, 122, 122, 122, 122, 122, 122,
                  122, 122, 122, 122, 122, 122, 117, 117, 160, 160)

TRAIN_KINDS = ("axle", "bogie", "single")


class TrainInputError(ValueError):
    """Invalid train input; ``field`` names the offending field ('positions', 'loads', ...)."""

    def __init__(self, message: str, *, field: str | None = None) -> None:
        super().__init__(f"train, field '{field}': {message}" if field else f"train: {message}")
        self.field = field
        self.reason = message


def _as_floats(values: object, field: str) -> tuple[float, ...]:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise TrainInputError(f"must be a sequence of numbers, got {values!r}",
                              field=field) from None
    if arr.ndim != 1:
        raise TrainInputError(f"must be one-dimensional, got shape {arr.shape}", field=field)
    if arr.size == 0:
        raise TrainInputError("must not be empty", field=field)
    if not np.all(np.isfinite(arr)):
        raise TrainInputError(f"must be finite numbers (no NaN/inf), got {arr.tolist()}",
                              field=field)
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class Train:
    """A row of constant downward axle loads.

    Parameters
    ----------
    positions : sequence of float
        Axle positions (m) measured from the first axle backwards along the train, sorted
        ascending, ≥ 0. Axle ``i`` is at ``x_front − positions[i]``.
    loads : sequence of float
        Axle loads (N), > 0, downward.
    name : str
        Optional label (not part of the physics; kept for tables and plots).

    Stored as tuples so that a train is hashable (a cache key).
    """

    positions: tuple[float, ...]
    loads: tuple[float, ...]
    name: str = ""

    def __post_init__(self) -> None:
        pos = _as_floats(self.positions, "positions")
        loads = _as_floats(self.loads, "loads")
        if len(pos) != len(loads):
            raise TrainInputError(f"{len(pos)} positions but {len(loads)} loads; the lengths "
                                  "must match", field="loads")
        if min(pos) < 0:
            raise TrainInputError(f"positions are measured backwards from the first axle and "
                                  f"must be >= 0, got {min(pos)}", field="positions")
        if any(b < a for a, b in zip(pos, pos[1:], strict=False)):
            raise TrainInputError(f"must be sorted ascending, got {list(pos)}", field="positions")
        if min(loads) <= 0:
            raise TrainInputError(f"axle loads (N, downward) must be > 0, got {min(loads)}",
                                  field="loads")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "loads", loads)

    @property
    def n_axles(self) -> int:
        """Number of loads."""
        return len(self.positions)

    @property
    def length(self) -> float:
        """Distance from the first to the last axle (m)."""
        return self.positions[-1] - self.positions[0]

    @property
    def total_load(self) -> float:
        """Sum of the loads (N)."""
        return math.fsum(self.loads)

    @property
    def positions_array(self) -> np.ndarray:
        """Positions as a float array (m), shape (n_axles,)."""
        return np.array(self.positions)

    @property
    def loads_array(self) -> np.ndarray:
        """Loads as a float array (N), shape (n_axles,)."""
        return np.array(self.loads)

    # ---- tables ------------------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None) -> Train:
        """Read a train from a CSV table with columns ``position_m`` and ``load_kN``.

        Raises :class:`TrainInputError` naming the file and line on bad content.
        """
        path = Path(path)
        positions: list[float] = []
        loads: list[float] = []
        try:
            with path.open(newline="", encoding="utf-8") as fh:
                reader = csv.DictReader(fh)
                cols = [c.strip() for c in (reader.fieldnames or [])]
                if "position_m" not in cols or "load_kN" not in cols:
                    raise TrainInputError(f"{path}: line 1: expected columns 'position_m' and "
                                          f"'load_kN', got {cols!r:.80}", field="columns")
                reader.fieldnames = cols
                for row in reader:
                    line = reader.line_num
                    for col, dest, to_si in (("position_m", positions, float),
                                             ("load_kN", loads, kn_to_n)):
                        raw = row.get(col)
                        raw = (raw if isinstance(raw, str) else "").strip()
                        try:
                            val = float(raw)
                        except ValueError:
                            raise TrainInputError(f"{path}: line {line}: {col} {raw!r:.40} is "
                                                  "not a number", field=col) from None
                        if not math.isfinite(val):
                            raise TrainInputError(f"{path}: line {line}: {col} must be finite, "
                                                  f"got {raw!r:.40}", field=col)
                        dest.append(to_si(val))
        except UnicodeDecodeError as err:
            raise TrainInputError(f"{path}: not a UTF-8 text file (byte {err.start})",
                                  field="file") from None
        except csv.Error as err:
            raise TrainInputError(f"{path}: not a CSV table ({err})", field="file") from None
        except OSError as err:
            raise TrainInputError(f"{path}: cannot read file: {err.strerror or err}",
                                  field="file") from None
        if not positions:
            raise TrainInputError(f"{path}: no axle rows", field="positions")
        try:
            return cls(tuple(positions), tuple(loads), name=name if name is not None else path.stem)
        except TrainInputError as exc:
            raise TrainInputError(f"{path}: {exc.reason}", field=exc.field) from None

    def to_csv(self, path: str | Path) -> Path:
        """Write the train as CSV (columns ``position_m``, ``load_kN``); returns the path."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["position_m", "load_kN"])
            for p, q in zip(self.positions, self.loads, strict=True):
                w.writerow([repr(p), repr(n_to_kn(q))])
        return path


def x2000(kind: str = "axle") -> Train:
    """The X2000 test train of the Ledsgaard measurements (DATA.md).

    ``kind``: ``"axle"`` — 20 axle loads, 2740 kN over 108 m; ``"bogie"`` — each consecutive
    axle pair summed at its midpoint (10 loads); ``"single"`` — the leading bogie alone as one
    load of 362 kN.
    """
    pos = np.array(X2000_POSITIONS)
    loads = kn_to_n(X2000_LOADS_KN)
    if kind == "axle":
        return Train(tuple(pos), tuple(loads), name="X2000 axles")
    bp = 0.5 * (pos[0::2] + pos[1::2])
    bl = loads[0::2] + loads[1::2]
    if kind == "bogie":
        return Train(tuple(bp), tuple(bl), name="X2000 bogies")
    if kind == "single":
        return Train((0.0,), (float(bl[0]),), name="X2000 single bogie")
    raise TrainInputError(f"kind must be one of {TRAIN_KINDS}, got {kind!r}", field="kind")
