"""A whole scenario — site, track, train, speeds, solver options — and its TOML file form.

File layout (every table and key is checked; unknown keys are errors)::

    name = "ledsgaard"                  # optional label
    description = "..."                 # optional
    speeds_kmh = [70.0, 200.0]          # or: speeds = [19.44, 55.56]  (m/s); stored in m/s

    [site]                              # exactly one of: preset | layers | winkler_k
    preset = "ledsgaard"                # a name of rd.presets.sites()
    damping = "hysteretic+viscous"      # optional: or "hysteretic" (DESIGN §2.1)

    [[site.layers]]                     # surface first; the last layer has no thickness
    thickness = 1.1                     # m (omit for the half-space)
    cs = 72.0                           # m/s  } either cs + cp
    cp = 500.0                          # m/s  }
    # E = 11.6e6                        # Pa   } or E + nu
    # nu = 0.49                         #      }
    rho = 1500.0                        # kg/m³
    eta = 0.04                          # loss factor

    [track]
    model = "model1"                    # model1 | model2 | model3
    preset = "model1"                   # optional: start from rd.presets.track(name)
    EI = 80e6                           # any field of the model's class (SI units)

    [train]                             # either a kind of the X2000 ...
    kind = "axle"                       # axle | bogie | single
    # positions = [0.0, 2.9]            # ... or a table of axles: m behind the first axle
    # loads_kN = [181.0, 181.0]         #     kN (or loads = [...] in N), downward

    [solver]
    method = "moving"                   # moving | finite
    coupling = "bell"                   # bell | width (DESIGN §2.2)
    f_max = 30.0                        # Hz (optional)
    [solver.options]                    # optional extra keyword options of rd.simulate
    n_elements = 500

    [soil_model]                        # optional: strain-compatible soil (rd.EquivalentLinear)
    model = "equivalent_linear"         # the only soil model
    preset = "ledsgaard"                # optional: start from ledsgaard_model(track)
    strain_ratio = 0.65                 # any setting of EquivalentLinear.SETTINGS (SI units)
    sublayer = 1.0                      # m
    [[soil_model.curves]]               # one per layer, surface first (one fewer: the
    model = "darendeli"                 #   half-space linear); an empty table: a linear layer
    PI = 30.0                           # hyperbolic: reference_strain, damping_min/max …
    OCR = 4.0                           # table: strain, modulus_ratio, damping (lists)

Everything is stored in SI (speeds m/s, loads N). :func:`save` writes a canonical form
(``speeds`` in m/s, loads in N, floats with ``repr`` precision), so ``save → load`` returns an
equal :class:`Scenario` and ``load → save → load`` is stable.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

from .track.models import TrackInputError
from .track.registry import TRACK_MODELS, model_key, track_model
from .units import kmh_to_ms, kn_to_n

if TYPE_CHECKING:
    from .soil.layers import Layer, SoilProfile
    from .soil.winkler import WinklerFoundation
    from .track.models import EulerBernoulliTrack, Model2Track, Model3Track
    from .trains import Train

Track: TypeAlias = "EulerBernoulliTrack | Model2Track | Model3Track"

__all__ = ["Scenario", "ScenarioError", "TableReader", "parse_scenario", "read_toml",
           "read_toml_text", "dumps_dict", "track_class", "track_fields", "track_int_fields",
           "SiteSpec", "LayerSpec", "TrackSpec", "TrainSpec",
           "SolverSpec", "SoilModelSpec", "load", "save", "loads", "dumps", "TRACK_MODELS",
           "METHODS",
           "COUPLINGS", "TRAIN_KINDS"]

METHODS = ("moving", "finite")
COUPLINGS = ("bell", "width")
TRAIN_KINDS = ("axle", "bogie", "single")
DAMPINGS = ("hysteretic+viscous", "hysteretic")


class ScenarioError(ValueError):
    """Invalid scenario or study input. The message names the file, the table and the key.

    Attributes ``source`` (file name or ``"<dict>"``), ``table`` (e.g. ``"site.layers[2]"``),
    ``key`` and ``reason``.
    """

    def __init__(self, reason: str, *, source: str = "<dict>", table: str = "",
                 key: str | None = None) -> None:
        where = f"[{table}]" if table else "(top level)"
        if key is not None:  # an empty key "" is a key too (and must be named)
            where += f" key {key!r}"
        super().__init__(f"{source}: {where}: {reason}")
        self.source, self.table, self.key, self.reason = source, table, key, reason


# --------------------------------------------------------------------------- typed value checks
def _finite_or_nan(x: int | float) -> float:
    """``float(x)``, or NaN for an integer beyond the float range (float() would overflow)."""
    try:
        return float(x)
    except OverflowError:
        return math.nan


class TableReader:
    """Reads typed values out of one table of a scenario/study file; its errors name the file
    (``source``) and the table (``table``, e.g. ``"site.layers[2]"``) plus the key.

    >>> r = TableReader("case.toml").sub("site")
    >>> r.number({"winkler_k": 1e7}, "winkler_k", positive=True)
    10000000.0
    >>> r.number({"winkler_k": -1}, "winkler_k", positive=True)
    Traceback (most recent call last):
    ...
    rail_dyn.scenario.ScenarioError: case.toml: [site] key 'winkler_k': must be > 0, got -1.0
    """

    def __init__(self, source: str, table: str = "") -> None:
        self.source, self.table = source, table

    def sub(self, name: str) -> TableReader:
        """The reader of the sub-table ``name`` of this table."""
        return TableReader(self.source, f"{self.table}.{name}" if self.table else name)

    def error(self, reason: str, key: str | None = None) -> ScenarioError:
        """A :class:`ScenarioError` located at this table (and ``key``)."""
        return ScenarioError(reason, source=self.source, table=self.table, key=key)

    def table_of(self, d: Any, allowed: set[str],
                 required: set[str] | frozenset[str] = frozenset()) -> dict[str, Any]:
        """``d`` as a dict after checking it is a table with only ``allowed`` keys and every
        ``required`` key."""
        if not isinstance(d, Mapping):
            raise self.error(f"must be a table, got {type(d).__name__}")
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise self.error(f"unknown key (allowed: {', '.join(sorted(allowed))})", unknown[0])
        missing = sorted(required - set(d))
        if missing:
            raise self.error("missing required key", missing[0])
        return dict(d)

    def number(self, d: Mapping[str, Any], key: str, *, positive: bool = False,
               nonneg: bool = False) -> float:
        """``d[key]`` as a finite float (bool refused), optionally > 0 or ≥ 0."""
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(f"must be a number, got {v!r}", key)
        v = _finite_or_nan(v)
        if not math.isfinite(v):
            raise self.error(f"must be a finite number within ±1.8e308, got {d[key]!r:.40}", key)
        if positive and v <= 0:
            raise self.error(f"must be > 0, got {v!r}", key)
        if nonneg and v < 0:
            raise self.error(f"must be >= 0, got {v!r}", key)
        return v

    def string(self, d: Mapping[str, Any], key: str,
               choices: tuple[str, ...] | None = None) -> str:
        """``d[key]`` as a string, optionally one of ``choices``."""
        v = d[key]
        if not isinstance(v, str):
            raise self.error(f"must be a string, got {v!r}", key)
        if choices is not None and v not in choices:
            raise self.error(f"must be one of {list(choices)}, got {v!r}", key)
        return v

    def numbers(self, d: Mapping[str, Any], key: str, *, positive: bool = False,
                allow_empty: bool = False) -> tuple[float, ...]:
        """``d[key]`` as a tuple of finite floats (a TOML array of numbers)."""
        v = d[key]
        if not isinstance(v, list):
            raise self.error(f"must be a list of numbers, got {v!r}", key)
        if not v and not allow_empty:
            raise self.error("must not be empty", key)
        out = []
        for i, x in enumerate(v):
            if (isinstance(x, bool) or not isinstance(x, int | float)
                    or not math.isfinite(_finite_or_nan(x))):
                raise self.error(f"item {i} must be a finite number, got {x!r:.40}", key)
            if positive and x <= 0:
                raise self.error(f"item {i} must be > 0, got {x!r}", key)
            out.append(float(x))
        return tuple(out)


# --------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class LayerSpec:
    """One layer as written in the file: ``E``+``nu`` or ``cs``+``cp`` (m/s), plus ``rho``
    (kg/m³), ``eta`` (–) and ``thickness`` (m; None for the half-space)."""

    thickness: float | None
    rho: float
    eta: float = 0.0
    E: float | None = None
    nu: float | None = None
    cs: float | None = None
    cp: float | None = None

    def to_layer(self) -> Layer:
        from .soil.layers import Layer

        if self.E is not None:
            return Layer(self.thickness, self.E, self.nu, self.rho, self.eta)
        return Layer.from_wave_speeds(self.thickness, self.cs, self.cp, self.rho, self.eta)

    def to_dict(self) -> dict:
        d: dict[str, Any] = {}
        if self.thickness is not None:
            d["thickness"] = self.thickness
        if self.E is not None:
            d["E"], d["nu"] = self.E, self.nu
        else:
            d["cs"], d["cp"] = self.cs, self.cp
        d["rho"], d["eta"] = self.rho, self.eta
        return d


@dataclass(frozen=True)
class SiteSpec:
    """The ground: exactly one of a preset name, explicit layers, or a Winkler bed ``k`` (N/m²).
    ``damping`` overrides the complex-modulus model of a layered profile (None: keep)."""

    preset: str | None = None
    layers: tuple[LayerSpec, ...] = ()
    winkler_k: float | None = None
    damping: str | None = None

    @property
    def is_winkler(self) -> bool:
        return self.winkler_k is not None

    def build(self) -> SoilProfile | WinklerFoundation:
        """The engine object: a :class:`SoilProfile` or a :class:`WinklerFoundation`."""
        from .soil.layers import SoilProfile
        from .soil.winkler import WinklerFoundation

        if self.winkler_k is not None:
            return WinklerFoundation(self.winkler_k)
        if self.preset is not None:
            from . import presets

            prof = presets.site(self.preset)
            return prof.with_damping(self.damping) if self.damping else prof
        return SoilProfile([lay.to_layer() for lay in self.layers],
                           damping=self.damping or "hysteretic+viscous")

    def explicit(self) -> SiteSpec:
        """The same layered site as explicit E–ν layers (for editing one layer's field)."""
        if self.winkler_k is not None:
            return self
        prof = self.build()
        layers = tuple(LayerSpec(lay.thickness, lay.rho, lay.eta, E=lay.E, nu=lay.nu)
                       for lay in prof.layers)
        return SiteSpec(layers=layers, damping=prof.damping)

    def to_dict(self) -> dict:
        d: dict[str, Any] = {}
        if self.preset is not None:
            d["preset"] = self.preset
        if self.winkler_k is not None:
            d["winkler_k"] = self.winkler_k
        if self.damping is not None:
            d["damping"] = self.damping
        if self.layers:
            d["layers"] = [lay.to_dict() for lay in self.layers]
        return d


def track_class(model: str) -> type:
    """The engine class of a registered track model (``"model1"`` …; TrackInputError 'model')."""
    return track_model(model).cls


def track_fields(model: str) -> tuple[str, ...]:
    """Names of the parameters a track model accepts (its dataclass fields, declaration order)."""
    return tuple(track_model(model).fields)


def track_int_fields(model: str) -> tuple[str, ...]:
    """Names of the integer-valued parameters of a track model (metadata ``integer=True``)."""
    return tuple(name for name, info in track_model(model).fields.items() if info.integer)


@dataclass(frozen=True)
class TrackSpec:
    """Track model name, an optional preset to start from, and parameter overrides (SI)."""

    model: str = "model1"
    preset: str | None = None
    params: tuple[tuple[str, float], ...] = ()

    def param_dict(self) -> dict[str, float]:
        return dict(self.params)

    def build(self) -> Track:
        """The engine track object (``EulerBernoulliTrack``, ``Model2Track``, ``Model3Track``)."""
        cls = track_class(self.model)
        if self.preset is not None:
            from . import presets

            base = presets.track(self.preset)
            return dataclasses.replace(base, **self.param_dict()) if self.params else base
        return cls(**self.param_dict())

    def with_param(self, name: str, value: float) -> TrackSpec:
        d = self.param_dict()
        d[name] = value
        return dataclasses.replace(self, params=tuple(sorted(d.items())))

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"model": self.model}
        if self.preset is not None:
            d["preset"] = self.preset
        d.update(self.params)
        return d


@dataclass(frozen=True)
class TrainSpec:
    """An X2000 ``kind`` or an explicit table of axles (positions m, loads N, downward)."""

    kind: str | None = "axle"
    positions: tuple[float, ...] | None = None
    loads: tuple[float, ...] | None = None

    def build(self) -> Train:
        """The engine :class:`~rail_dyn.trains.Train`."""
        from . import trains

        if self.kind is not None:
            return trains.x2000(self.kind)
        return trains.Train(self.positions, self.loads)

    def to_dict(self) -> dict:
        if self.kind is not None:
            return {"kind": self.kind}
        return {"positions": list(self.positions), "loads": list(self.loads)}


@dataclass(frozen=True)
class SolverSpec:
    """Solver choice and options (``f_max`` Hz; extra options passed to ``rd.simulate``)."""

    method: str = "moving"
    coupling: str = "bell"
    f_max: float | None = None
    options: tuple[tuple[str, Any], ...] = ()

    def kwargs(self) -> dict[str, Any]:
        """Keyword options for ``rd.simulate`` / ``rd.speed_sweep`` (without ``method``)."""
        kw: dict[str, Any] = {"coupling": self.coupling}
        if self.f_max is not None:
            kw["f_max"] = self.f_max
        kw.update(self.options)
        return kw

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"method": self.method, "coupling": self.coupling}
        if self.f_max is not None:
            d["f_max"] = self.f_max
        if self.options:
            d["options"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.options}
        return d


SOIL_MODELS = ("equivalent_linear",)
SOIL_MODEL_PRESETS = ("ledsgaard",)


def _frozen(v: Any) -> Any:
    """Lists → tuples (hashable, comparable) for the stored soil-model settings."""
    return tuple(_frozen(x) for x in v) if isinstance(v, list | tuple) else v


def _thawed(v: Any) -> Any:
    return [_thawed(x) for x in v] if isinstance(v, tuple) else v


@dataclass(frozen=True)
class SoilModelSpec:
    """The ``[soil_model]`` table: a strain-compatible soil (:class:`rail_dyn.EquivalentLinear`).

    ``preset`` ("ledsgaard": :func:`rail_dyn.soil.equivalent_linear.ledsgaard_model`, whose
    surcharge follows the track) or None; ``curves`` (one spec per layer as sorted key/value
    pairs, empty for a linear layer; None: the preset's) and ``settings`` (sorted pairs of
    :attr:`rail_dyn.EquivalentLinear.SETTINGS`, SI units)."""

    model: str = "equivalent_linear"
    preset: str | None = None
    curves: tuple[tuple[tuple[str, Any], ...], ...] | None = None
    settings: tuple[tuple[str, Any], ...] = ()

    def build(self, track: Any = None) -> Any:
        """The :class:`rail_dyn.EquivalentLinear` (``track``: for the preset's surcharge)."""
        from .soil.equivalent_linear import EquivalentLinear, ledsgaard_model

        settings = {k: _thawed(v) for k, v in self.settings}
        curves = None if self.curves is None else [
            {k: _thawed(v) for k, v in c} or None for c in self.curves]
        if self.preset == "ledsgaard":
            model = ledsgaard_model(track, **settings)
            if curves is None:
                return model
            d = model.to_dict()
            d["curves"] = curves
            return EquivalentLinear.from_dict(d)
        return EquivalentLinear.from_dict({"curves": curves or [], **settings})

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"model": self.model}
        if self.preset is not None:
            d["preset"] = self.preset
        d.update({k: _thawed(v) for k, v in self.settings})
        if self.curves is not None:
            d["curves"] = [{k: _thawed(v) for k, v in c} for c in self.curves]
        return d


MODEL1_REFERENCE = TrackSpec(model="model1", params=(("EI", 80e6), ("loss", 0.01),
                                                    ("mass", 18270.0), ("width", 9.0)))
"""Article I Table 2 / Article II Table 1 Model 1 beam (EI N·m², mass kg/m, width m)."""


@dataclass(frozen=True)
class Scenario:
    """One complete, immutable input: site, track, train, speeds (m/s) and solver options."""

    site: SiteSpec = field(default_factory=lambda: SiteSpec(preset="ledsgaard"))
    track: TrackSpec = field(default_factory=lambda: MODEL1_REFERENCE)
    train: TrainSpec = field(default_factory=TrainSpec)
    speeds: tuple[float, ...] = (kmh_to_ms(70.0),)
    solver: SolverSpec = field(default_factory=SolverSpec)
    name: str = ""
    description: str = ""
    soil_model: SoilModelSpec | None = None

    def build(self) -> tuple[SoilProfile | WinklerFoundation, Track, Train]:
        """Engine objects ``(soil, track, train)``."""
        return self.site.build(), self.track.build(), self.train.build()

    def solver_kwargs(self, track: Any = None) -> dict[str, Any]:
        """:meth:`SolverSpec.kwargs` plus ``soil_model`` (the built
        :class:`rail_dyn.EquivalentLinear`) when the scenario has a ``[soil_model]``."""
        kw = self.solver.kwargs()
        if self.soil_model is not None:
            kw["soil_model"] = self.soil_model.build(self.track.build() if track is None
                                                     else track)
        return kw

    def to_dict(self) -> dict:
        """Plain nested dict in the file layout (SI: ``speeds`` m/s, loads N)."""
        d: dict[str, Any] = {}
        if self.name:
            d["name"] = self.name
        if self.description:
            d["description"] = self.description
        d["speeds"] = list(self.speeds)
        d["site"] = self.site.to_dict()
        d["track"] = self.track.to_dict()
        d["train"] = self.train.to_dict()
        d["solver"] = self.solver.to_dict()
        if self.soil_model is not None:
            d["soil_model"] = self.soil_model.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "<dict>") -> Scenario:
        """Validated scenario from a nested dict (the file layout); errors name source, table,
        key."""
        return parse_scenario(d, TableReader(source))


# --------------------------------------------------------------------------- parsing
SCENARIO_KEYS = {"name", "description", "speeds", "speeds_kmh", "site", "track", "train",
                 "solver", "soil_model"}


def _parse_speeds(d: Mapping, ctx: TableReader) -> tuple[float, ...]:
    if "speeds" in d and "speeds_kmh" in d:
        raise ctx.error("give either 'speeds' (m/s) or 'speeds_kmh', not both", "speeds_kmh")
    if "speeds" in d:
        return ctx.numbers(d, "speeds", positive=True)
    if "speeds_kmh" in d:
        return tuple(kmh_to_ms(v) for v in ctx.numbers(d, "speeds_kmh", positive=True))
    raise ctx.error("missing required key (or 'speeds_kmh')", "speeds")


def parse_scenario(d: Mapping[str, Any], ctx: TableReader, *,
                   extra_keys: set[str] | frozenset[str] = frozenset()) -> Scenario:
    """Validated :class:`Scenario` from the file layout read by ``ctx`` (errors name the table
    and key); ``extra_keys`` are top-level keys another format (a study file) allows beside."""
    d = ctx.table_of(d, SCENARIO_KEYS | set(extra_keys), {"site", "track", "train"})
    name = ctx.string(d, "name") if "name" in d else ""
    desc = ctx.string(d, "description") if "description" in d else ""
    speeds = _parse_speeds(d, ctx)
    site = _parse_site(d["site"], ctx.sub("site"))
    track = _parse_track(d["track"], ctx.sub("track"))
    train = _parse_train(d["train"], ctx.sub("train"))
    solver = _parse_solver(d.get("solver", {}), ctx.sub("solver"))
    soil_model = (_parse_soil_model(d["soil_model"], ctx.sub("soil_model"), site, track)
                  if "soil_model" in d else None)
    return Scenario(site=site, track=track, train=train, speeds=speeds, solver=solver, name=name,
                    description=desc, soil_model=soil_model)


def _parse_soil_model(d: Any, ctx: TableReader, site: SiteSpec,
                      track: TrackSpec) -> SoilModelSpec:
    """The ``[soil_model]`` table, validated by building the model (and matching its curves to
    the site's layers): a bad value raises ScenarioError at ``soil_model`` (settings) or
    ``soil_model.curves[i]`` (the layer's curve) naming the key."""
    from .soil.equivalent_linear import EquivalentLinear
    from .soil.layers import SoilInputError

    settings_keys = set(EquivalentLinear.SETTINGS)
    d = ctx.table_of(d, {"model", "preset", "curves"} | settings_keys)
    model = ctx.string(d, "model", SOIL_MODELS) if "model" in d else "equivalent_linear"
    preset = ctx.string(d, "preset", SOIL_MODEL_PRESETS) if "preset" in d else None
    curves = None
    if "curves" in d:
        raw = d["curves"]
        if not isinstance(raw, list):
            raise ctx.error("must be an array of tables ([[soil_model.curves]]), one per layer",
                            "curves")
        for i, c in enumerate(raw):
            if not isinstance(c, Mapping):
                raise ctx.sub(f"curves[{i}]").error(f"must be a table, got {type(c).__name__}")
        curves = tuple(tuple(sorted((k, _frozen(v)) for k, v in c.items())) for c in raw)
    elif preset is None:
        raise ctx.error("missing required key (one curve table per layer, or preset)", "curves")
    for k in sorted(set(d) & settings_keys):
        v = d[k]
        if isinstance(v, Mapping | list) or (isinstance(v, bool) and k != "max_iterations"):
            raise ctx.error(f"must be a number or a string, got {v!r}", k)
    settings = tuple(sorted((k, d[k]) for k in set(d) & settings_keys))
    spec = SoilModelSpec(model=model, preset=preset, curves=curves, settings=settings)
    try:
        built = spec.build(track.build())
        if not site.is_winkler:
            built.layer_curves(site.build())
    except SoilInputError as err:
        if err.layer is not None:
            raise ctx.sub(f"curves[{err.layer}]").error(err.reason, err.field) from None
        raise ctx.error(err.reason, err.field) from None
    return spec


def _parse_layer(d: Any, ctx: TableReader, last: bool) -> LayerSpec:
    d = ctx.table_of(d, {"thickness", "E", "nu", "cs", "cp", "rho", "eta"}, {"rho"})
    if "thickness" in d:
        h = ctx.number(d, "thickness", positive=True)
    elif last:
        h = None
    else:
        raise ctx.error("missing required key (only the last layer, the half-space, has none)",
                        "thickness")
    if last and h is not None:
        raise ctx.error("the last layer is the half-space and must not have a thickness",
                        "thickness")
    rho = ctx.number(d, "rho", positive=True)
    eta = ctx.number(d, "eta", nonneg=True) if "eta" in d else 0.0
    has_e, has_c = ("E" in d or "nu" in d), ("cs" in d or "cp" in d)
    if has_e and has_c:
        raise ctx.error("give either E and nu, or cs and cp, not both", "cs" if "cs" in d else "cp")
    if has_e:
        for k in ("E", "nu"):
            if k not in d:
                raise ctx.error("missing required key (E and nu go together)", k)
        spec = LayerSpec(h, rho, eta, E=ctx.number(d, "E", positive=True),
                         nu=ctx.number(d, "nu"))
    elif has_c:
        for k in ("cs", "cp"):
            if k not in d:
                raise ctx.error("missing required key (cs and cp go together)", k)
        spec = LayerSpec(h, rho, eta, cs=ctx.number(d, "cs", positive=True),
                         cp=ctx.number(d, "cp", positive=True))
    else:
        raise ctx.error("missing required key (give E and nu, or cs and cp)", "E")
    from .soil.layers import SoilInputError

    try:
        layer = spec.to_layer()
        if not all(math.isfinite(c) and c > 0 for c in (layer.cs, layer.cp, layer.E)):
            # e.g. rho = 1e-309 passes a "> 0" check but gives c_S = inf
            raise ctx.error(f"gives wave speeds out of range (c_S = {layer.cs:g} m/s, c_P = "
                            f"{layer.cp:g} m/s)", "rho")
    except SoilInputError as err:
        raise ctx.error(err.reason, err.field) from None
    except (OverflowError, ZeroDivisionError):  # e.g. c_P² beyond the float range
        raise ctx.error("value out of the range of the layer equations",
                        "cp" if has_c else "E") from None
    return spec


def _parse_site(d: Any, ctx: TableReader) -> SiteSpec:
    d = ctx.table_of(d, {"preset", "layers", "winkler_k", "damping"})
    given = [k for k in ("preset", "layers", "winkler_k") if k in d]
    if len(given) != 1:
        raise ctx.error("give exactly one of 'preset', 'layers' or 'winkler_k'"
                        + (f" (got {given})" if given else ""), given[-1] if given else "preset")
    damping = ctx.string(d, "damping", DAMPINGS) if "damping" in d else None
    if "preset" in d:
        from . import presets

        name = ctx.string(d, "preset", tuple(presets.sites()))
        return SiteSpec(preset=name, damping=damping)
    if "winkler_k" in d:
        if damping is not None:
            raise ctx.error("a Winkler bed has no damping model", "damping")
        return SiteSpec(winkler_k=ctx.number(d, "winkler_k", positive=True))
    rows = d["layers"]
    if not isinstance(rows, list) or not rows:
        raise ctx.error("must be a non-empty array of layer tables ([[site.layers]])", "layers")
    layers = tuple(_parse_layer(r, ctx.sub(f"layers[{i}]"), i == len(rows) - 1)
                   for i, r in enumerate(rows))
    return SiteSpec(layers=layers, damping=damping)


def _parse_track(d: Any, ctx: TableReader) -> TrackSpec:
    if not isinstance(d, Mapping):
        raise ctx.error(f"must be a table, got {type(d).__name__}")
    preset = None
    if "preset" in d:
        from . import presets

        preset = ctx.string(d, "preset", tuple(presets.tracks()))
    preset_model = model_key(presets.track(preset)) if preset is not None else None
    if "model" in d:
        model = ctx.string(d, "model", tuple(TRACK_MODELS))
        if preset_model is not None and model != preset_model:
            raise ctx.error(f"preset {preset!r} is a {preset_model} track, not {model}", "preset")
    else:
        model = preset_model or "model1"
    allowed_fields = set(track_fields(model))
    d = ctx.table_of(d, {"model", "preset"} | allowed_fields)
    if preset is None and not (set(d) - {"model", "preset"}):
        raise ctx.error("give a 'preset' or the model's parameters "
                        f"({', '.join(sorted(allowed_fields))})", "preset")
    int_fields = set(track_int_fields(model))
    params = []
    for k in sorted(set(d) - {"model", "preset"}):
        if k in int_fields:
            if isinstance(d[k], bool) or not isinstance(d[k], int):
                raise ctx.error(f"must be an integer, got {d[k]!r}", k)
            params.append((k, d[k]))
        else:
            params.append((k, ctx.number(d, k)))
    params = tuple(params)
    spec = TrackSpec(model=model, preset=preset, params=params)
    try:
        spec.build()
    except TrackInputError as err:
        raise ctx.error(err.reason, err.field) from None
    return spec


def _parse_train(d: Any, ctx: TableReader) -> TrainSpec:
    d = ctx.table_of(d, {"kind", "positions", "loads", "loads_kN"})
    if "kind" in d:
        if set(d) - {"kind"}:
            raise ctx.error("give either 'kind' or a table of axles, not both",
                            sorted(set(d) - {"kind"})[0])
        return TrainSpec(kind=ctx.string(d, "kind", TRAIN_KINDS))
    if "positions" not in d:
        raise ctx.error("missing required key (or 'kind')", "positions")
    if "loads" in d and "loads_kN" in d:
        raise ctx.error("give either 'loads' (N) or 'loads_kN', not both", "loads_kN")
    pos = ctx.numbers(d, "positions")
    if "loads" in d:
        loads = ctx.numbers(d, "loads", positive=True)
    elif "loads_kN" in d:
        loads = tuple(kn_to_n(v) for v in ctx.numbers(d, "loads_kN", positive=True))
    else:
        raise ctx.error("missing required key (or 'loads_kN')", "loads")
    spec = TrainSpec(kind=None, positions=pos, loads=loads)
    try:
        spec.build()
    except ValueError as err:
        raise ctx.error(getattr(err, "reason", str(err)), getattr(err, "field", None)) from None
    return spec


def _parse_solver(d: Any, ctx: TableReader) -> SolverSpec:
    d = ctx.table_of(d, {"method", "coupling", "f_max", "options"})
    method = ctx.string(d, "method", METHODS) if "method" in d else "moving"
    coupling = ctx.string(d, "coupling", COUPLINGS) if "coupling" in d else "bell"
    f_max = ctx.number(d, "f_max", positive=True) if "f_max" in d else None
    options: tuple = ()
    if "options" in d:
        octx = ctx.sub("options")
        opts = d["options"]
        if not isinstance(opts, Mapping):
            raise ctx.error("must be a table", "options")
        for k, v in opts.items():
            if k in ("method", "coupling", "f_max", "progress"):
                raise octx.error("set this in [solver] itself, not in [solver.options]", k)
            if isinstance(v, Mapping) or (isinstance(v, list) and not all(
                    isinstance(x, int | float) and not isinstance(x, bool) for x in v)):
                raise octx.error("must be a number, string, boolean or a list of numbers, "
                                 f"got {v!r}", k)
        options = tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                               for k, v in opts.items()))
    return SolverSpec(method=method, coupling=coupling, f_max=f_max, options=options)


# --------------------------------------------------------------------------- TOML I/O
def _toml_key(k: str) -> str:
    if k and all(c.isalnum() or c in "_-" for c in k):
        return k
    return _toml_value(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)  # shortest repr: round-trips exactly
    if isinstance(v, str):
        out = v.replace("\\", "\\\\").replace('"', '\\"')
        out = out.replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r")
        return f'"{out}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list | tuple) and bool(v) and all(isinstance(x, Mapping) for x in v)


def _dump_table(d: Mapping, prefix: str, out: list[str]) -> None:
    scalars = [(k, v) for k, v in d.items() if not isinstance(v, Mapping)
               and not _is_table_array(v)]
    for k, v in scalars:
        out.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in d.items():
        name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
        if isinstance(v, Mapping):
            out.append("")
            out.append(f"[{name}]")
            _dump_table(v, name, out)
        elif _is_table_array(v):
            for item in v:
                out.append("")
                out.append(f"[[{name}]]")
                _dump_table(item, name, out)


def dumps_dict(d: Mapping) -> str:
    """A small TOML writer for nested dicts of str/int/float/bool/lists/tables."""
    out: list[str] = []
    _dump_table(d, "", out)
    return "\n".join(out).lstrip("\n") + "\n"


def dumps(scenario: Scenario) -> str:
    """The scenario as TOML text (canonical SI form)."""
    return dumps_dict(scenario.to_dict())


def loads(text: str, source: str = "<string>") -> Scenario:
    """Scenario from TOML text."""
    return Scenario.from_dict(read_toml_text(text, source), source)


def read_toml_text(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"not valid TOML: {err}", source=source) from None


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; a missing or malformed file raises :class:`ScenarioError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ScenarioError(f"cannot read file: {err.strerror or err}", source=str(path)) from None
    except UnicodeDecodeError as err:
        raise ScenarioError(f"not a UTF-8 text file (undecodable byte at offset {err.start})",
                            source=str(path)) from None
    return read_toml_text(text, str(path))


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file (see the module docstring for the layout)."""
    return Scenario.from_dict(read_toml(path), str(path))


def save(scenario: Scenario, path: str | Path) -> Path:
    """Write ``scenario`` as TOML (canonical SI form); returns the path."""
    path = Path(path)
    path.write_text(dumps(scenario), encoding="utf-8")
    return path
