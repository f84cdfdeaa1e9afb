"""Parameter studies (Article II): a base scenario, varied parameters, a speed list → a tidy table.

A :class:`Study` is a base :class:`~rail_dyn.scenario.Scenario`, one or more :class:`Vary`
entries (their Cartesian product gives the cases) and a :class:`StudySpeeds` list — absolute
(m/s) or, as in Article II, fractions of the Rayleigh speed of a named layer of each case's own
soil (``relative_to = "layer -1"``: the bottom layer, the half-space).

Parameters that can be varied::

    "site"                    a preset site name (rd.presets.sites())
    "layer N E|nu|eta|rho|thickness"   field of layer N of the case's soil (N may be negative)
    "track FIELD"             a field of the track model (Model 1: EI, mass, width, loss)
    "train kind"              axle | bogie | single (X2000)
    "winkler k"               the spring stiffness of a Winkler site, N/m²

Values are absolute (``values``) or multiples of the case's base value (``factors``).

Each case is one speed sweep (``rd.speed_sweep``; moving solver unless the study or the base
scenario asks for ``finite``); DAF(v) = peak-to-peak(v)/peak-to-peak(lowest speed) (DESIGN §2.5).
With ``refine`` (study key; default true for the moving solver, false for the finite one, whose
every extra speed is a full run) each local DAF maximum is refined to 1 km/h and the extra
speeds are rows with ``refined`` true — the curve a report plots is sampled finely at its peaks,
including a narrow critical-speed peak between grid speeds (the sweep seeds the speeds around the
track–soil resonance, :mod:`rail_dyn.sweeps`).
The result table has one row per case × speed with columns ``case_id``, the varied parameters,
``speed`` (m/s), ``speed_kmh``, ``v/c_R``, ``peak_up``, ``peak_down``, ``peak_to_peak`` (m,
upward positive), ``daf`` and ``refined``.

Resumable runs: with ``out=DIR`` every finished case is written to ``DIR/cases/<case_id>.csv``
(atomic rename) and ``DIR/study.json`` holds the study definition and its hash; a re-run skips
finished cases and refuses a directory that belongs to a different study.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import executors as _executors
from .cache import CACHE
from .counters import Counter
from .scenario import (
    METHODS,
    TRAIN_KINDS,
    Scenario,
    SiteSpec,
    TableReader,
    dumps_dict,
    parse_scenario,
    read_toml,
    track_fields,
)
from .sweeps import speed_sweep
from .units import kmh_to_ms, ms_to_kmh

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Study", "Vary", "StudySpeeds", "Case", "StudyResult", "StudyError", "run_study",
           "load_study", "save_study", "COLUMNS", "LAYER_FIELDS", "CASE_COUNTER"]

LAYER_FIELDS = ("E", "nu", "eta", "rho", "thickness")
COLUMNS = ("speed", "speed_kmh", "v/c_R", "peak_up", "peak_down", "peak_to_peak", "daf",
           "refined")
STUDY_FORMAT = 2
"""Version of the study directory layout (2: refined DAF maxima, a ``refined`` column)."""


class StudyError(ValueError):
    """Invalid study definition or output directory (message names the field / path)."""


CASE_COUNTER = Counter("study cases")
"""Case computations (tests prove that no case is computed twice)."""


# --------------------------------------------------------------------------- definitions
@dataclass(frozen=True)
class Vary:
    """One varied parameter: ``values`` (absolute) or, with ``factors=True``, multiples of the
    case's base value."""

    parameter: str
    values: tuple[Any, ...]
    factors: bool = False

    def to_dict(self) -> dict:
        return {"parameter": self.parameter,
                ("factors" if self.factors else "values"): list(self.values)}


@dataclass(frozen=True)
class StudySpeeds:
    """Either absolute ``speeds`` (m/s) or ``fractions`` of the Rayleigh speed of the layer named
    by ``relative_to`` (``"layer N"``) of each case's soil."""

    speeds: tuple[float, ...] | None = None
    fractions: tuple[float, ...] | None = None
    relative_to: str | None = None

    def to_dict(self) -> dict:
        if self.fractions is not None:
            return {"relative_to": self.relative_to, "fractions": list(self.fractions)}
        return {"speeds": list(self.speeds)}


@dataclass(frozen=True)
class Case:
    """One case: its id, the varied values, the fully resolved scenario (speeds in m/s), the
    reference Rayleigh speed for ``v/c_R`` (m/s, NaN for a Winkler bed) and the method."""

    case_id: str
    values: tuple[tuple[str, Any], ...]
    scenario: Scenario
    c_ref: float
    method: str
    refine: bool = False


def _parse_parameter(name: str, base: Scenario, where: str = "study.vary") -> tuple[str, ...]:
    """Split ``name`` into its parts and check it exists on the base scenario's kind of model."""
    parts = name.split()
    if parts == ["site"] or parts == ["train", "kind"] or parts == ["winkler", "k"]:
        return tuple(parts)
    if len(parts) == 3 and parts[0] == "layer":
        try:
            int(parts[1])
        except ValueError:
            raise StudyError(f"[{where}] parameter {name!r}: layer index must be an integer"
                             ) from None
        if parts[2] not in LAYER_FIELDS:
            raise StudyError(f"[{where}] parameter {name!r}: a layer has no field {parts[2]!r}; "
                             f"use one of {list(LAYER_FIELDS)}")
        return tuple(parts)
    if len(parts) == 2 and parts[0] == "track":
        fields = track_fields(base.track.model)
        if parts[1] not in fields:
            raise StudyError(f"[{where}] parameter {name!r}: track model {base.track.model!r} "
                             f"has no field {parts[1]!r}; use one of {list(fields)}")
        return tuple(parts)
    raise StudyError(f"[{where}] unknown parameter {name!r}; use 'site', 'layer N FIELD', "
                     "'track FIELD', 'train kind' or 'winkler k'")


def _current_value(s: Scenario, parts: tuple[str, ...]) -> Any:
    if parts[0] == "layer":
        prof = s.site.build()
        lay = prof.layers[int(parts[1])]
        return getattr(lay, parts[2])
    if parts[0] == "track":
        params = s.track.param_dict()
        if parts[1] in params:
            return params[parts[1]]
        return getattr(s.track.build(), parts[1])
    if parts[0] == "winkler":
        return s.site.winkler_k
    if parts == ("train", "kind"):
        return s.train.kind
    return s.site.preset


def _apply(s: Scenario, name: str, parts: tuple[str, ...], value: Any) -> Scenario:
    """A copy of ``s`` with parameter ``name`` set to ``value``; errors name the parameter."""
    from .soil.layers import SoilInputError

    try:
        if parts == ("site",):
            from . import presets

            if value not in presets.sites():
                raise StudyError(f"parameter 'site': unknown preset {value!r}; choose one of "
                                 f"{sorted(presets.sites())}")
            return dataclasses.replace(s, site=SiteSpec(preset=value, damping=s.site.damping))
        if parts == ("train", "kind"):
            if value not in TRAIN_KINDS:
                raise StudyError(f"parameter 'train kind': must be one of {list(TRAIN_KINDS)}, "
                                 f"got {value!r}")
            return dataclasses.replace(s, train=dataclasses.replace(s.train, kind=value,
                                                                    positions=None, loads=None))
        if parts == ("winkler", "k"):
            if not s.site.is_winkler:
                raise StudyError("parameter 'winkler k': the site is not a Winkler bed")
            return dataclasses.replace(s, site=SiteSpec(winkler_k=float(value)))
        if parts[0] == "layer":
            if s.site.is_winkler:
                raise StudyError(f"parameter {name!r}: the site is a Winkler bed (no layers)")
            site = s.site.explicit()
            idx = int(parts[1])
            n = len(site.layers)
            if not -n <= idx < n:
                raise StudyError(f"parameter {name!r}: the site has {n} layer(s), no layer {idx}")
            idx %= n
            if parts[2] == "thickness" and idx == n - 1:
                raise StudyError(f"parameter {name!r}: the last layer is the half-space and has "
                                 "no thickness")
            layers = list(site.layers)
            layers[idx] = dataclasses.replace(layers[idx], **{parts[2]: float(value)})
            layers[idx].to_layer()
            return dataclasses.replace(s, site=dataclasses.replace(site, layers=tuple(layers)))
        if parts[0] == "track":
            new = dataclasses.replace(s, track=s.track.with_param(parts[1], float(value)))
            new.track.build()
            return new
    except SoilInputError as err:
        raise StudyError(f"parameter {name!r} = {value!r}: {err.reason}") from None
    except (TypeError, ValueError) as err:
        if isinstance(err, StudyError):
            raise
        raise StudyError(f"parameter {name!r} = {value!r}: {err}") from None
    raise StudyError(f"unknown parameter {name!r}")  # pragma: no cover - parsed before


def _reference_speed(soil: Any, relative_to: str | None) -> float:
    """Rayleigh speed (m/s) of the layer named ``relative_to`` ("layer N"), NaN for Winkler."""
    if not hasattr(soil, "layers"):
        return math.nan
    parts = (relative_to or "layer -1").split()
    if len(parts) != 2 or parts[0] != "layer":
        raise StudyError("[study.speeds] key 'relative_to': must be 'layer N', got "
                         f"{relative_to!r}")
    try:
        return soil.layers[int(parts[1])].cr
    except (ValueError, IndexError):
        raise StudyError(f"[study.speeds] key 'relative_to': {relative_to!r} is not a layer of "
                         f"a {len(soil.layers)}-layer site") from None


_ORDER = {"site": 0, "train": 1, "winkler": 2, "layer": 3, "track": 4}


@dataclass(frozen=True)
class Study:
    """Base scenario × Cartesian product of :class:`Vary` values × a speed list."""

    base: Scenario
    vary: tuple[Vary, ...]
    speeds: StudySpeeds
    name: str = "study"
    description: str = ""
    method: str | None = None
    refine: bool | None = None

    def __post_init__(self) -> None:
        if not self.vary:
            raise StudyError("[study] key 'vary': give at least one varied parameter")
        seen = set()
        for v in self.vary:
            if v.parameter in seen:
                raise StudyError(f"[study.vary] parameter {v.parameter!r} is given twice")
            seen.add(v.parameter)
            if not v.values:
                raise StudyError(f"[study.vary] parameter {v.parameter!r}: empty list of values")
            _parse_parameter(v.parameter, self.base)
        sp = self.speeds
        if sp.fractions is not None:
            if not sp.fractions:
                raise StudyError("[study.speeds] key 'fractions': empty speed list")
            if any(not (f > 0 and math.isfinite(f)) for f in sp.fractions):
                raise StudyError("[study.speeds] key 'fractions': every fraction must be > 0")
        elif not sp.speeds:
            raise StudyError("[study.speeds] key 'speeds': empty speed list")
        elif any(not (v > 0 and math.isfinite(v)) for v in sp.speeds):
            raise StudyError("[study.speeds] key 'speeds': every speed must be > 0 m/s")
        if self.method is not None and self.method not in METHODS:
            raise StudyError(f"[study] key 'method': must be one of {list(METHODS)}")
        if self.refine is not None and not isinstance(self.refine, bool):
            raise StudyError(f"[study] key 'refine': must be true or false, got {self.refine!r}")
        self.cases()  # every case must be buildable: errors surface now, not mid-run

    @property
    def n_cases(self) -> int:
        return math.prod(len(v.values) for v in self.vary)

    def cases(self) -> list[Case]:
        """All cases, in a fixed order (the Cartesian product in the order of ``vary``)."""
        parsed = [(v, _parse_parameter(v.parameter, self.base)) for v in self.vary]
        apply_order = sorted(range(len(parsed)), key=lambda i: _ORDER[parsed[i][1][0]])
        method = self.method or self.base.solver.method
        out = []
        for n, combo in enumerate(itertools.product(*(v.values for v in self.vary))):
            s = self.base
            values: list[tuple[str, Any]] = []
            for i in apply_order:
                v, parts = parsed[i]
                value = combo[i]
                if v.factors:
                    base_value = _current_value(s, parts)
                    if not isinstance(base_value, int | float):
                        raise StudyError(f"[study.vary] parameter {v.parameter!r}: factors need "
                                         "a numeric parameter")
                    value = base_value * float(value)
                s = _apply(s, v.parameter, parts, value)
            for v, _ in parsed:  # columns in the order the user gave
                i = [p[0].parameter for p in parsed].index(v.parameter)
                val = combo[i]
                if v.factors:
                    values.append((f"{v.parameter} factor", float(val)))
                    values.append((v.parameter, _current_value(s, parsed[i][1])))
                else:
                    values.append((v.parameter, val))
            soil = s.site.build()
            c_ref = _reference_speed(soil, self.speeds.relative_to)
            if self.speeds.fractions is not None:
                if math.isnan(c_ref):
                    raise StudyError("[study.speeds] key 'relative_to': a Winkler site has no "
                                     "Rayleigh speed; give absolute speeds")
                speeds = tuple(f * c_ref for f in self.speeds.fractions)
            else:
                speeds = self.speeds.speeds
            s = dataclasses.replace(s, speeds=speeds,
                                    solver=dataclasses.replace(s.solver, method=method))
            refine = self.refine if self.refine is not None else method == "moving"
            out.append(Case(f"case{n:04d}", tuple(values), s, c_ref, method, refine))
        return out

    def to_dict(self) -> dict:
        """Nested dict in the study-file layout, with the base scenario inline."""
        d = self.base.to_dict()
        study: dict[str, Any] = {"name": self.name}
        if self.description:
            study["description"] = self.description
        if self.method is not None:
            study["method"] = self.method
        if self.refine is not None:
            study["refine"] = self.refine
        study["speeds"] = self.speeds.to_dict()
        study["vary"] = [v.to_dict() for v in self.vary]
        d["study"] = study
        return d

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` and :data:`STUDY_FORMAT` (identifies a
        study directory; a directory written by another layout version is refused)."""
        text = json.dumps({"format": STUDY_FORMAT, **self.to_dict()}, sort_keys=True,
                          separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "<dict>",
                  base_dir: str | Path | None = None) -> Study:
        """Study from the file layout: a ``[study]`` table plus either ``base = "file.toml"``
        (relative to ``base_dir``) or the scenario tables inline."""
        ctx = TableReader(source)
        if not isinstance(d, Mapping) or "study" not in d:
            raise ctx.error("missing required table", "study")
        sctx = ctx.sub("study")
        st = sctx.table_of(d["study"], {"name", "description", "base", "method", "refine", "vary",
                                        "speeds"}, {"vary"})
        rest = {k: v for k, v in d.items() if k != "study"}
        if "base" in st:
            if rest:
                raise ctx.error("with [study] base = ..., the scenario comes from that file; "
                                "remove this key", sorted(rest)[0])
            bpath = Path(sctx.string(st, "base"))
            if not bpath.is_absolute():
                bpath = Path(base_dir or ".") / bpath
            from .scenario import load

            base = load(bpath)
        else:
            rest.setdefault("speeds", [1.0])  # scenario speeds are replaced by the study's
            base = parse_scenario(rest, ctx)
        name = sctx.string(st, "name") if "name" in st else Path(source).stem
        desc = sctx.string(st, "description") if "description" in st else ""
        method = sctx.string(st, "method", METHODS) if "method" in st else None
        refine = st.get("refine")
        if refine is not None and not isinstance(refine, bool):
            raise sctx.error(f"must be true or false, got {refine!r}", "refine")
        vary = []
        rows = st["vary"]
        if not isinstance(rows, list) or not rows:
            raise sctx.error("must be a non-empty array of tables ([[study.vary]])", "vary")
        for i, row in enumerate(rows):
            vctx = sctx.sub(f"vary[{i}]")
            row = vctx.table_of(row, {"parameter", "values", "factors"}, {"parameter"})
            param = vctx.string(row, "parameter")
            if ("values" in row) == ("factors" in row):
                raise vctx.error("give exactly one of 'values' or 'factors'", "values")
            key = "values" if "values" in row else "factors"
            vals = row[key]
            if not isinstance(vals, list) or not vals:
                raise vctx.error("must be a non-empty list", key)
            if param in ("site", "train kind"):
                if key == "factors" or not all(isinstance(x, str) for x in vals):
                    raise vctx.error(f"{param!r} takes a list of names", key)
                vary.append(Vary(param, tuple(vals)))
            else:
                vary.append(Vary(param, vctx.numbers(row, key), factors=key == "factors"))
        speeds = _parse_study_speeds(st.get("speeds"), sctx.sub("speeds"), base)
        try:
            return cls(base=base, vary=tuple(vary), speeds=speeds, name=name, description=desc,
                       method=method, refine=refine)
        except StudyError as err:
            raise StudyError(f"{source}: {err}") from None


def _parse_study_speeds(d: Any, ctx: TableReader, base: Scenario) -> StudySpeeds:
    if d is None:
        return StudySpeeds(speeds=base.speeds)
    d = ctx.table_of(d, {"speeds", "speeds_kmh", "fractions", "relative_to"})
    if "fractions" in d or "relative_to" in d:
        if "speeds" in d or "speeds_kmh" in d:
            raise ctx.error("give fractions + relative_to, or absolute speeds, not both",
                            "fractions")
        for k in ("fractions", "relative_to"):
            if k not in d:
                raise ctx.error("missing required key (fractions and relative_to go together)",
                                k)
        return StudySpeeds(fractions=ctx.numbers(d, "fractions", positive=True),
                           relative_to=ctx.string(d, "relative_to"))
    if "speeds" in d and "speeds_kmh" in d:
        raise ctx.error("give either 'speeds' (m/s) or 'speeds_kmh', not both", "speeds_kmh")
    if "speeds_kmh" in d:
        return StudySpeeds(speeds=tuple(kmh_to_ms(v) for v in ctx.numbers(d, "speeds_kmh",
                                                                           positive=True)))
    if "speeds" in d:
        return StudySpeeds(speeds=ctx.numbers(d, "speeds", positive=True))
    raise ctx.error("missing required key ('fractions' + 'relative_to', 'speeds' or "
                    "'speeds_kmh')", "speeds")


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (``base`` paths are relative to the file)."""
    path = Path(path)
    return Study.from_dict(read_toml(path), str(path), base_dir=path.parent)


def save_study(study: Study, path: str | Path) -> Path:
    """Write ``study`` as a self-contained TOML file (base scenario inline)."""
    path = Path(path)
    path.write_text(dumps_dict(study.to_dict()), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- computing a case
def compute_case(case: Case) -> str:
    """Run one case (a speed sweep) and return its rows as CSV text (the unit of storage: the
    same text whether it is computed in a thread, in a Dask worker, or read back from disk)."""
    soil, track, train = case.scenario.build()
    kwargs = case.scenario.solver.kwargs()
    speeds = tuple(float(v) for v in case.scenario.speeds)
    # the same physical case in another study (a family's reference value is the reference
    # case of every other family) is one sweep: the sweep is a pure function of these inputs
    key = ("studies.sweep", soil, track, train, speeds, case.method, case.refine,
           tuple(sorted(kwargs.items())))
    tab = CACHE.get_or_compute(key, lambda: speed_sweep(
        soil, track, train, np.asarray(speeds), case.method, refine=case.refine,
        **kwargs)).copy()
    CASE_COUNTER.add()
    tab.insert(1, "speed_kmh", ms_to_kmh(tab["speed"].to_numpy()))
    tab.insert(2, "v/c_R", tab["speed"] / case.c_ref)
    for j, (k, v) in enumerate(case.values):
        tab.insert(j, k, v)
    tab.insert(0, "case_id", case.case_id)
    return tab.to_csv(index=False)


class _HookedCase:
    """Picklable wrapper calling ``hook(case_id)`` before computing (tests inject failures)."""

    def __init__(self, hook: Callable[[str], None] | None) -> None:
        self.hook = hook

    def __call__(self, case: Case) -> str:
        if self.hook is not None:
            self.hook(case.case_id)
        return compute_case(case)


# --------------------------------------------------------------------------- running a study
@dataclass
class StudyResult:
    """The tidy table (one row per case × speed), the cases, and how many were computed now."""

    study: Study
    table: pd.DataFrame
    n_computed: int
    n_skipped: int
    out: Path | None = None

    @property
    def curves(self) -> dict[str, pd.DataFrame]:
        """DAF curves: case_id → DataFrame(speed, speed_kmh, v/c_R, daf)."""
        return {cid: g[["speed", "speed_kmh", "v/c_R", "daf"]].reset_index(drop=True)
                for cid, g in self.table.groupby("case_id", sort=False)}


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _prepare_out(study: Study, out: Path) -> None:
    """Check (or create) the study directory; refuse one that belongs to another study."""
    meta = out / "study.json"
    digest = study.digest()
    if meta.exists():
        try:
            old = json.loads(meta.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as err:
            raise StudyError(f"{meta}: unreadable study record ({err})") from None
        if old.get("hash") != digest:
            raise StudyError(f"{out} holds results of a different study "
                             f"({old.get('name', '?')!r}); refusing to resume into it — choose "
                             "another --out directory")
        return
    if (out / "cases").exists():
        raise StudyError(f"{out} has a cases/ directory but no study.json; refusing to mix "
                         "results — choose another --out directory")
    (out / "cases").mkdir(parents=True, exist_ok=True)
    _atomic_write(meta, json.dumps({"format": STUDY_FORMAT, "name": study.name, "hash": digest,
                                    "n_cases": study.n_cases, "study": study.to_dict()},
                                   indent=1, sort_keys=True))


def _table(texts: list[str]) -> pd.DataFrame:
    import pandas as pd

    return pd.concat([pd.read_csv(io.StringIO(t)) for t in texts], ignore_index=True)


def run_study(study: Study, out: str | Path | None = None, *, executor: Any = None,
              progress: bool = False, hook: Callable[[str], None] | None = None) -> StudyResult:
    """Run every case of ``study`` and return the :class:`StudyResult`.

    ``out``: directory for resumable results (``cases/<case_id>.csv``, ``study.json``,
    ``results.csv``); finished cases found there are not recomputed. ``executor``: None
    (threads), an int (that many threads), a ``distributed.Client`` or a scheduler address.
    ``progress``: show a tqdm bar. ``hook(case_id)``: called before each case is computed (for
    tests: raise to simulate a failure).
    """
    cases = study.cases()
    ex = _executors.resolve(executor)  # connect first: an unreachable scheduler writes nothing
    texts: dict[str, str] = {}
    out_dir = Path(out) if out is not None else None
    if out_dir is not None:
        _prepare_out(study, out_dir)
        for c in cases:
            p = out_dir / "cases" / f"{c.case_id}.csv"
            if p.exists():
                texts[c.case_id] = p.read_text(encoding="utf-8")
    todo = [c for c in cases if c.case_id not in texts]
    n_skipped = len(cases) - len(todo)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cases), initial=n_skipped, desc=study.name, unit="case",
                   leave=False)

    def on_done(case: Case, text: str) -> None:
        if out_dir is not None:
            _atomic_write(out_dir / "cases" / f"{case.case_id}.csv", text)
        texts[case.case_id] = text
        if bar is not None:
            bar.update(1)

    try:
        ex.run(_HookedCase(hook), todo, on_done)
    finally:
        if bar is not None:
            bar.close()
    table = _table([texts[c.case_id] for c in cases])
    if out_dir is not None:
        _atomic_write(out_dir / "results.csv", table.to_csv(index=False))
    return StudyResult(study, table, len(todo), n_skipped, out_dir)

