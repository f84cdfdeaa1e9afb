"""The dashboard's state: ``param`` classes that own every input and build the engine objects.

Independent of Panel (only ``param``, ``pandas`` and the engine), so it is unit-tested without a
server. Views bind to these parameters; :class:`DashboardState` validates after every change and
stores a readable message per input group (which layer, which field, why) instead of raising into
the UI. The last valid :class:`Inputs` stays available in ``DashboardState.inputs``.

Units: SI inside (m, Pa, kg/m³, N). The only edge units are the speed in km/h (``speed_kmh``),
the Young's modulus column of the layer table in MPa and the train loads in kN — all converted
here, in one place.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pandas as pd
import param

from .. import presets, trains
from ..soil.layers import SoilInputError, SoilProfile
from ..soil.winkler import WinklerFoundation
from ..track import registry
from ..track.models import TrackInputError
from ..units import kmh_to_ms, ms_to_kmh
from .store import Inputs

# ---------------------------------------------------------------------------------------------
# Layer table columns (keys → display titles). E is shown in MPa: a widget edge unit.
E_NU_COLUMNS = {"thickness": "h (m)", "E_MPa": "E (MPa)", "nu": "ν (–)", "rho": "ρ (kg/m³)",
                "eta": "η (–)"}
CS_CP_COLUMNS = {"thickness": "h (m)", "cs": "c_S (m/s)", "cp": "c_P (m/s)", "rho": "ρ (kg/m³)",
                 "eta": "η (–)"}
ENTRY_MODES = {"E–ν": E_NU_COLUMNS, "c_S–c_P": CS_CP_COLUMNS}
FIELD_LABELS = {"thickness": "h", "E": "E", "E_MPa": "E", "nu": "ν", "rho": "ρ", "eta": "η",
                "cs": "c_S", "cp": "c_P", "k": "k", "damping": "damping"}

CUSTOM = "custom"


class InputError(ValueError):
    """An input the dashboard cannot turn into an engine object; ``group`` names the input group
    ('site', 'track', 'train', 'speed', 'solver'), ``message`` is the text shown next to it."""

    def __init__(self, group: str, message: str):
        super().__init__(f"{group}: {message}")
        self.group = group
        self.message = message


def soil_error_message(err: SoilInputError) -> str:
    """'Layer 2, c_S: shear-wave speed must be > 0 m/s, got -3.0' (1-based layer numbers)."""
    parts = []
    if err.layer is not None:
        parts.append(f"Layer {err.layer + 1}")
    if err.field:
        parts.append(FIELD_LABELS.get(err.field, err.field))
    where = ", ".join(parts)
    return f"{where}: {err.reason}" if where else err.reason


def profile_to_frame(profile: SoilProfile, mode: str) -> pd.DataFrame:
    """The layer table of ``profile`` in entry mode ``mode`` ('E–ν' or 'c_S–c_P').

    The half-space row has thickness NaN."""
    def r(v: float) -> float:  # 12 significant digits: hides round-off of the E–ν ↔ c conversion
        return float(f"{v:.12g}")

    rows = []
    for lay in profile.layers:
        h = np.nan if lay.thickness is None else lay.thickness
        if mode == "E–ν":
            rows.append({"thickness": h, "E_MPa": r(lay.E / 1e6), "nu": r(lay.nu),
                         "rho": lay.rho, "eta": lay.eta})
        else:
            rows.append({"thickness": h, "cs": r(lay.cs), "cp": r(lay.cp), "rho": lay.rho,
                         "eta": lay.eta})
    return pd.DataFrame(rows, columns=list(ENTRY_MODES[mode]))


def frame_to_profile(frame: pd.DataFrame, mode: str, damping: str = "hysteretic+viscous",
                     name: str = "") -> SoilProfile:
    """Build a :class:`SoilProfile` from the layer table; raises :class:`SoilInputError` naming
    the (0-based) layer and the field. The last row is the half-space whatever its thickness."""
    if mode not in ENTRY_MODES:
        raise SoilInputError(f"unknown entry mode {mode!r}", field="mode")
    missing = [c for c in ENTRY_MODES[mode] if c not in frame.columns]
    if missing:
        raise SoilInputError(f"layer table lacks columns {missing}")
    if len(frame) == 0:
        raise SoilInputError("needs at least one layer (the half-space)")
    rows = []
    n = len(frame)
    for i, rec in enumerate(frame.to_dict("records")):
        h = rec["thickness"]
        if i == n - 1:
            h = None  # the bottom row is the half-space
        elif h is None or (isinstance(h, float) and math.isnan(h)):
            raise SoilInputError("thickness is required above the half-space (last row)",
                                 layer=i, field="thickness")
        row: dict[str, Any] = {"thickness": h, "rho": rec["rho"], "eta": rec["eta"]}
        if mode == "E–ν":
            E = rec["E_MPa"]
            try:
                E = float(E) * 1e6
            except (TypeError, ValueError):
                raise SoilInputError(f"must be a number, got {E!r}", layer=i, field="E") from None
            row.update(E=E, nu=rec["nu"])
        else:
            row.update(cs=rec["cs"], cp=rec["cp"])
        rows.append(row)
    return SoilProfile.from_rows(rows, damping=damping, name=name)


def wave_speed_frame(profile: SoilProfile) -> pd.DataFrame:
    """Derived wave speeds per layer: c_P, c_S, exact c_R in m/s and km/h."""
    rows = []
    for i, ws in enumerate(profile.wave_speeds()):
        rows.append({"layer": i + 1, "cP_ms": ws.cp, "cS_ms": ws.cs, "cR_ms": ws.cr,
                     "cP_kmh": float(ms_to_kmh(ws.cp)), "cS_kmh": float(ms_to_kmh(ws.cs)),
                     "cR_kmh": float(ms_to_kmh(ws.cr))})
    return pd.DataFrame(rows)


WAVE_SPEED_TITLES = {"layer": "layer", "cP_ms": "c_P (m/s)", "cS_ms": "c_S (m/s)",
                     "cR_ms": "c_R (m/s)", "cP_kmh": "c_P (km/h)", "cS_kmh": "c_S (km/h)",
                     "cR_kmh": "c_R (km/h)"}


# ---------------------------------------------------------------------------------------------
class SiteState(param.Parameterized):
    """The ground: a preset or edited layered profile, or a Winkler spring bed."""

    preset = param.Selector(default=presets.DEFAULT_SITE,
                            objects=[*presets.sites(), CUSTOM], label="Site preset",
                            doc="Preset site (DATA.md); editing the table switches to 'custom'.")
    foundation = param.Selector(default="layered", objects=["layered", "winkler"],
                                label="Ground model",
                                doc="'layered': viscoelastic layered half-space; 'winkler': "
                                    "a bed of independent springs (no waves).")
    entry_mode = param.Selector(default="c_S–c_P", objects=list(ENTRY_MODES),
                                label="Layer entry",
                                doc="Enter layers by Young's modulus and Poisson's ratio, or by "
                                    "shear and compression wave speeds.")
    damping = param.Selector(default="hysteretic+viscous",
                             objects=["hysteretic+viscous", "hysteretic"], label="Soil damping",
                             doc="Complex-modulus model (DESIGN §2.1).")
    layers = param.DataFrame(default=None, allow_None=True, label="Layers",
                             doc="Layer table, surface first; the last row is the half-space.")
    winkler_k = param.Number(default=50e6, bounds=(1e3, 1e11), label="Winkler k (N/m²)",
                             doc="Spring stiffness per metre of track per metre of deflection, "
                                 "N/m².")
    error = param.String(default="", doc="Message for the site inputs ('' when valid).")

    def __init__(self, **params):
        super().__init__(**params)
        self._profile: SoilProfile | None = None
        self._loading_preset = False
        if self.layers is None:
            self._load_preset()
        self._validate()

    # -- preset / mode changes -----------------------------------------------------------------
    @param.depends("preset", watch=True)
    def _load_preset(self) -> None:
        if self.preset == CUSTOM:
            return
        profile = presets.site(self.preset)
        self._loading_preset = True
        try:
            self.param.update(layers=profile_to_frame(profile, self.entry_mode),
                              damping=profile.damping)
        finally:
            self._loading_preset = False

    @param.depends("entry_mode", watch=True)
    def _convert_table(self) -> None:
        if self._profile is None:
            # No valid profile to convert from: start again from the preset (or the default).
            name = self.preset if self.preset != CUSTOM else presets.DEFAULT_SITE
            profile = presets.site(name)
        else:
            profile = self._profile
        self._loading_preset = True
        try:
            self.layers = profile_to_frame(profile, self.entry_mode)
        finally:
            self._loading_preset = False

    @param.depends("layers", "damping", "foundation", "winkler_k", watch=True)
    def _validate(self) -> None:
        try:
            profile = frame_to_profile(self.layers, self.entry_mode, self.damping,
                                       name=self.preset if self.preset != CUSTOM else CUSTOM)
        except SoilInputError as err:
            self.error = soil_error_message(err)
            return
        edited = (not self._loading_preset and self.preset != CUSTOM
                  and not _same_profile(profile, presets.site(self.preset)))
        if edited:
            # an edit away from the preset: the profile is named "custom" by this very
            # validation (not only by the next one), so one edit gives one snapshot whether the
            # table reports it in one event or two (Tabulator: the edit and the new value)
            profile = dataclasses.replace(profile, name=CUSTOM)
        old = self._profile
        if old is not None and old.name == profile.name and _same_profile(profile, old):
            # the E–ν ↔ c_S–c_P conversion only rounds (12 digits): keep the exact profile, so
            # switching the entry mode changes no snapshot and recomputes nothing
            profile = old
        self._profile = profile
        self.error = ""
        if edited:
            self.preset = CUSTOM

    def mark_edited(self) -> None:
        """Call after editing ``layers`` in place (Tabulator edits mutate the frame)."""
        self.param.trigger("layers")

    # -- rows ------------------------------------------------------------------------------------
    def add_layer(self) -> None:
        """Insert a copy of the top layer (2 m thick) above the half-space."""
        df = self.layers.copy()
        new = df.iloc[[0]].copy()
        new.loc[:, "thickness"] = 2.0 if len(df) == 1 else df["thickness"].iloc[0]
        if len(df) == 1:
            df = pd.concat([new, df], ignore_index=True)
        else:
            df = pd.concat([df.iloc[:-1], new, df.iloc[[-1]]], ignore_index=True)
        self.layers = df

    def remove_layer(self, index: int | None = None) -> None:
        """Remove row ``index`` (default: the layer just above the half-space). The half-space
        itself is never removed; with one row nothing happens."""
        df = self.layers
        if len(df) <= 1:
            return
        if index is None:
            index = len(df) - 2
        index = min(max(int(index), 0), len(df) - 1)
        if index == len(df) - 1:
            index = len(df) - 2
        self.layers = df.drop(df.index[index]).reset_index(drop=True)

    # -- results ---------------------------------------------------------------------------------
    @property
    def profile(self) -> SoilProfile | None:
        """The last valid layered profile (None before the first valid table)."""
        return self._profile

    def soil(self) -> SoilProfile | WinklerFoundation:
        """The engine's ground object; raises :class:`InputError` when invalid."""
        if self.foundation == "winkler":
            try:
                return WinklerFoundation(self.winkler_k)
            except SoilInputError as err:
                raise InputError("site", soil_error_message(err)) from None
        if self.error or self._profile is None:
            raise InputError("site", self.error or "no valid layer table")
        return self._profile

    def wave_speeds(self) -> pd.DataFrame:
        """Derived wave-speed table of the last valid profile."""
        if self._profile is None:
            return pd.DataFrame(columns=list(WAVE_SPEED_TITLES))
        return wave_speed_frame(self._profile)

    def rayleigh_speed(self) -> float:
        """Reference surface-wave speed (m/s): the smallest layer Rayleigh speed of the profile.

        This is the v/c_R reference of the dashboard (a lower bound of the fundamental-mode
        phase velocity's low-frequency limit); NaN for a Winkler bed (no waves)."""
        if self.foundation == "winkler" or self._profile is None:
            return float("nan")
        return min(ws.cr for ws in self._profile.wave_speeds())


def _same_profile(a: SoilProfile, b: SoilProfile, rtol: float = 1e-9) -> bool:
    if len(a.layers) != len(b.layers) or a.damping != b.damping:
        return False
    for la, lb in zip(a.layers, b.layers, strict=True):
        if (la.thickness is None) != (lb.thickness is None):
            return False
        pairs = [(la.E, lb.E), (la.nu, lb.nu), (la.rho, lb.rho), (la.eta, lb.eta)]
        if la.thickness is not None:
            pairs.append((la.thickness, lb.thickness))
        if not all(math.isclose(x, y, rel_tol=rtol, abs_tol=1e-12) for x, y in pairs):
            return False
    return True


# ---------------------------------------------------------------------------------------------
TRACK_MODELS = {m.label: m.key for m in registry.TRACK_MODELS.values()}
"""Menu label → registry key of every track model (:mod:`rail_dyn.track.registry`)."""


def _track_param_class(model: str) -> type[param.Parameterized]:
    """A param class with one parameter per field of the registered model ``model``: label,
    unit, widget range (softbounds) and optionality from its field metadata
    (:func:`rail_dyn.track.fields.field_info`); defaults are the class defaults (the DATA.md
    preset). No hard bounds here: the engine validates and names the field in its message, which
    the track card shows."""
    entry = registry.track_model(model)
    attrs: dict[str, Any] = {"__doc__": entry.description, "model": model}
    for name, info in entry.fields.items():
        default = entry.cls.__dataclass_fields__[name].default
        doc = f"{info.doc} ({info.unit})" if info.doc else f"{info.label}, {info.unit}."
        kind = param.Integer if info.integer else param.Number
        attrs[name] = kind(default=default, label=info.label, doc=doc,
                           allow_None=info.optional, softbounds=info.softbounds)

    def build(self: param.Parameterized) -> Any:
        return entry.build(**{n: getattr(self, n) for n in entry.fields})

    attrs["build"] = build
    return type(f"{entry.cls.__name__}Params", (param.Parameterized,), attrs)


_PARAM_CLASSES = {key: _track_param_class(key) for key in registry.TRACK_MODELS}


def track_params(model: str) -> param.Parameterized:
    """A fresh parameter object for track model ``model`` ('model1', 'model2', 'model3')."""
    return _PARAM_CLASSES[model]()


class TrackState(param.Parameterized):
    """Track model selector and the selected model's parameters."""

    model = param.Selector(default=registry.TRACK_MODELS["model1"].label,
                           objects=list(TRACK_MODELS),
                           label="Track model", doc="Track–embankment model (Article I Fig. 2).")
    params = param.ClassSelector(class_=param.Parameterized, label="Track parameters",
                                 doc="Parameters of the selected model.")
    error = param.String(default="")

    def __init__(self, **params):
        super().__init__(**params)
        if self.params is None:
            self._new_params()

    @param.depends("model", watch=True)
    def _new_params(self) -> None:
        self.params = track_params(TRACK_MODELS[self.model])

    def track(self) -> Any:
        """The engine's track object; raises :class:`InputError` when invalid or unavailable."""
        try:
            obj = self.params.build()
        except TrackInputError as err:
            info = registry.track_model(self.model_key).fields.get(err.field)
            self.error = f"{info.label if info else err.field}: {err.reason}"
            raise InputError("track", self.error) from None
        except (TypeError, ValueError) as err:
            self.error = str(err)
            raise InputError("track", self.error) from None
        self.error = ""
        return obj

    @property
    def model_key(self) -> str:
        """'model1', 'model2' or 'model3'."""
        return TRACK_MODELS[self.model]

    def values(self) -> dict[str, float]:
        """The selected model's parameters, SI."""
        return {n: getattr(self.params, n) for n in self.params.param if n != "name"}


# ---------------------------------------------------------------------------------------------
MAX_UPLOAD_BYTES = 1_000_000
"""Largest accepted upload (train CSV, scenario TOML), bytes."""

TRAIN_KINDS = {"X2000 axles": "axle", "X2000 bogies": "bogie", "single bogie": "single",
               "custom": CUSTOM}


def parse_train_csv(data: bytes | str) -> pd.DataFrame:
    """Parse an uploaded train table: columns ``x`` (m) and ``load`` (kN), one axle per row.

    Header names are matched loosely (``x``, ``x_m``, ``position``; ``load``, ``P``,
    ``load_kN``). Raises :class:`InputError` ('train') with the reason."""
    text = data.decode("utf-8") if isinstance(data, bytes) else data
    try:
        df = pd.read_csv(io.StringIO(text), comment="#")
    except Exception as err:  # pandas raises many parser errors
        raise InputError("train", f"could not read the CSV: {err}") from None
    cols = {c.strip().lower(): c for c in df.columns}
    xc = next((cols[c] for c in ("x", "x_m", "position", "position_m") if c in cols), None)
    pc = next((cols[c] for c in ("load", "p", "load_kn", "p_kn") if c in cols), None)
    if xc is None or pc is None:
        raise InputError("train", "the CSV needs columns 'x' (m) and 'load' (kN); got "
                                  f"{list(df.columns)}")
    out = pd.DataFrame({"x": pd.to_numeric(df[xc], errors="coerce"),
                        "load_kN": pd.to_numeric(df[pc], errors="coerce")})
    bad = out.isna().any(axis=1)
    if bad.any():
        raise InputError("train", f"row {int(np.flatnonzero(bad)[0]) + 1}: x and load must be "
                                  "numbers")
    return out


class TrainState(param.Parameterized):
    """Train preset (X2000 as axles, bogies or a single bogie) or a custom axle table."""

    kind = param.Selector(default="X2000 axles", objects=list(TRAIN_KINDS), label="Train",
                          doc="X2000 test train (DATA.md) as axle loads, bogie loads, one bogie, "
                              "or a custom table.")
    custom = param.DataFrame(default=None, allow_None=True, label="Custom axles",
                             doc="Columns x (m, from the first axle) and load_kN (kN, downward).")
    error = param.String(default="")
    upload_error = param.String(default="", doc="Why the last uploaded CSV was refused.")

    @param.depends("kind", watch=True)
    def _forget_upload_error(self) -> None:
        if TRAIN_KINDS[self.kind] != CUSTOM:
            self.upload_error = ""

    def set_custom_csv(self, data: bytes | str) -> None:
        """Load an uploaded CSV as the custom train; a refused file sets ``upload_error`` (shown
        next to the upload, and the snapshot is not updated) — never silently ignored."""
        try:
            if len(data) > MAX_UPLOAD_BYTES:
                raise InputError("train", f"the file is larger than 1 MB ({len(data)} bytes); "
                                          "refused")
            custom = parse_train_csv(data)
            trains.Train(tuple(np.asarray(custom["x"], float)),
                         tuple(np.asarray(custom["load_kN"], float) * 1e3))
        except InputError as err:
            self.param.update(upload_error=err.message, kind="custom")
            return
        except ValueError as err:  # the engine's TrainInputError names the field
            self.param.update(upload_error=f"train CSV: {err}", kind="custom")
            return
        self.param.update(custom=custom, upload_error="", kind="custom")

    def train(self) -> trains.Train:
        """The engine's train; raises :class:`InputError` when invalid or unavailable."""
        if self.upload_error:
            # a rejected upload stays reported until a valid upload or another train replaces it
            raise InputError("train", self.upload_error)
        try:
            if TRAIN_KINDS[self.kind] == CUSTOM:
                if self.custom is None or len(self.custom) == 0:
                    raise ValueError("upload a CSV with columns x (m) and load (kN)")
                obj = trains.Train(tuple(np.asarray(self.custom["x"], float)),
                                   tuple(np.asarray(self.custom["load_kN"], float) * 1e3))
            else:
                obj = trains.x2000(TRAIN_KINDS[self.kind])
        except ValueError as err:
            self.error = str(err)
            raise InputError("train", self.error) from None
        self.error = ""
        return obj


# ---------------------------------------------------------------------------------------------
class DashboardState(param.Parameterized):
    """All inputs of one dashboard session, validated together.

    ``errors`` maps an input group ('site', 'track', 'train', 'speed', 'solver') to the message
    shown next to it; ``inputs`` is the last valid :class:`Inputs` (kept when a later edit is
    invalid)."""

    speed_kmh = param.Number(default=185.0, bounds=(5.0, 500.0), step=1.0, label="Speed (km/h)",
                             doc="Train speed, km/h (converted to m/s for the engine).")
    method = param.Selector(default="moving", objects=["moving", "finite"], label="Solver",
                            doc="'moving': steady state in the train frame (live); 'finite': the "
                                "thesis's finite track, run on demand.")
    f_max = param.Number(default=30.0, bounds=(5.0, 100.0), label="f_max (Hz)",
                         doc="Highest frequency of the solution, Hz.")
    observation_x = param.Number(default=218.0, bounds=(20.0, 315.0),
                                 label="Observation point (m)",
                                 doc="Finite solver: position on the 335 m model (m) where the "
                                     "history is read; peaks are averaged over the nodes within "
                                     "±17 m (default 218 m: Article II's 201–235 m). The moving "
                                     "solver's steady state is the same at every point.")
    coupling = param.Selector(default="bell", objects=["bell", "width"], label="Soil coupling",
                              doc="Track–soil coupling weight (DESIGN §2.2): the seed's Gaussian "
                                  "bell, or a width-averaged Gaussian (Sheng et al. 1999).")
    soil_model = param.Parameter(default=None, label="Soil model",
                                 doc="Soil model passed to the solver unchanged (None: linear "
                                     "viscoelastic; issue 13's equivalent-linear model).")
    errors = param.Dict(default={}, doc="Input group → message.")
    inputs = param.ClassSelector(class_=Inputs, allow_None=True, default=None,
                                 doc="The last valid inputs.")

    def __init__(self, **params):
        site = params.pop("site", None) or SiteState()
        track = params.pop("track", None) or TrackState()
        train = params.pop("train", None) or TrainState()
        super().__init__(**params)
        self.site, self.track, self.train = site, track, train
        self._hold = False
        self.speed_events_at: dict[str, float] = {}
        """``time.perf_counter()`` when a speed slider's latest ``value`` and ``value_throttled``
        (release) events reached the server (keys "value", "release"): instrumentation, the
        status card's split of a move (the time before the submission)."""
        for sub in (site, track, train):
            sub.param.watch(lambda *_: self.validate(), list(sub.param))
        track.param.watch(self._watch_track_params, "params")
        self._watch_track_params()
        self.validate()

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """Change several inputs as one: validation (and so the snapshot) waits until the end
        (lessons, uploads)."""
        self._hold = True
        try:
            yield
        finally:
            self._hold = False
            self.site._validate()
            self.validate()

    def _watch_track_params(self, *_):
        p = self.track.params
        p.param.watch(lambda *_: self.validate(), [n for n in p.param if n != "name"])

    @property
    def speed(self) -> float:
        """Train speed, m/s."""
        return float(kmh_to_ms(self.speed_kmh))

    @param.depends("speed_kmh", "method", "f_max", "observation_x", "coupling", "soil_model",
                   watch=True)
    def validate(self) -> Inputs | None:
        """Build the engine objects; record messages; keep the last valid :class:`Inputs`."""
        if self._hold:
            return self.inputs
        errors: dict[str, str] = {}
        built: dict[str, Any] = {}
        for group, fn in (("site", self.site.soil), ("track", self.track.track),
                          ("train", self.train.train)):
            try:
                built[group] = fn()
            except InputError as err:
                errors[group] = err.message
        if not errors:
            new = Inputs(built["site"], built["track"], built["train"], self.speed, self.method,
                         float(self.f_max), float(self.observation_x), self.coupling,
                         self.soil_model)
            if self.inputs is not None and new.fingerprint == self.inputs.fingerprint:
                if self.errors:
                    self.errors = {}
            else:
                self.param.update(errors=errors, inputs=new)
        elif errors != self.errors:
            self.errors = errors
        return None if errors else self.inputs

    # -- scenarios (rail_dyn.scenario) -----------------------------------------------------------
    def to_scenario(self, name: str = "dashboard", description: str = "") -> Any:
        """The current inputs as a :class:`rail_dyn.scenario.Scenario` (speeds = the current
        speed, m/s). Raises :class:`InputError` while an input is invalid."""
        from .. import scenario as sc

        if self.errors:
            group, msg = next(iter(self.errors.items()))
            raise InputError(group, f"fix this input before saving: {msg}")
        site = self.site
        if site.foundation == "winkler":
            site_spec = sc.SiteSpec(winkler_k=float(site.winkler_k))
        elif site.preset != CUSTOM:
            site_spec = sc.SiteSpec(preset=site.preset, damping=site.damping)
        else:
            layers = []
            n = len(site.layers)
            for i, rec in enumerate(site.layers.to_dict("records")):
                h = None if i == n - 1 else float(rec["thickness"])
                if site.entry_mode == "E–ν":
                    layers.append(sc.LayerSpec(h, float(rec["rho"]), float(rec["eta"]),
                                               E=float(rec["E_MPa"]) * 1e6, nu=float(rec["nu"])))
                else:
                    layers.append(sc.LayerSpec(h, float(rec["rho"]), float(rec["eta"]),
                                               cs=float(rec["cs"]), cp=float(rec["cp"])))
            site_spec = sc.SiteSpec(layers=tuple(layers), damping=site.damping)
        # None (an optional field left at "not modelled", e.g. Model 1's EA) has no TOML form:
        # omitted, the scenario takes the class default
        values = {k: v for k, v in self.track.values().items() if v is not None}
        track_spec = sc.TrackSpec(model=self.track.model_key,
                                  params=tuple(sorted(values.items())))
        kind = TRAIN_KINDS[self.train.kind]
        if kind == CUSTOM:
            tr = self.train.custom
            train_spec = sc.TrainSpec(kind=None, positions=tuple(float(x) for x in tr["x"]),
                                      loads=tuple(float(p) * 1e3 for p in tr["load_kN"]))
        else:
            train_spec = sc.TrainSpec(kind=kind)
        solver = sc.SolverSpec(method=self.method, coupling=self.coupling, f_max=float(self.f_max))
        return sc.Scenario(site=site_spec, track=track_spec, train=train_spec,
                           speeds=(self.speed,), solver=solver, name=name,
                           description=description)

    def apply_scenario(self, scenario: Any) -> None:
        """Set every input from a :class:`rail_dyn.scenario.Scenario` (first speed → slider)."""
        self._hold = True
        try:
            site = self.site
            spec = scenario.site
            if spec.winkler_k is not None:
                site.param.update(foundation="winkler", winkler_k=spec.winkler_k)
            elif spec.preset is not None:
                # the preset first, then the foundation: in one update the site's validation
                # (a watcher of ``foundation``) could run before the preset's layers are loaded
                # and find the old site's table, and mark the preset "custom" (seen going from
                # a Winkler bed to a preset: the uploaded Ledsgaard became the clay lesson's
                # two layers)
                site.preset = spec.preset
                site.foundation = "layered"
                if spec.damping:
                    site.damping = spec.damping
            else:
                mode = "c_S–c_P" if all(lay.cs is not None for lay in spec.layers) else "E–ν"
                rows = []
                for lay in spec.layers:
                    h = np.nan if lay.thickness is None else lay.thickness
                    if mode == "E–ν":
                        E = lay.E if lay.E is not None else lay.to_layer().E
                        nu = lay.nu if lay.nu is not None else lay.to_layer().nu
                        rows.append({"thickness": h, "E_MPa": E / 1e6, "nu": nu,
                                     "rho": lay.rho, "eta": lay.eta})
                    else:
                        rows.append({"thickness": h, "cs": lay.cs, "cp": lay.cp,
                                     "rho": lay.rho, "eta": lay.eta})
                site._loading_preset = True
                try:
                    site.param.update(foundation="layered", preset=CUSTOM, entry_mode=mode)
                    site.param.update(layers=pd.DataFrame(rows, columns=list(ENTRY_MODES[mode])),
                                      damping=spec.damping or "hysteretic+viscous")
                finally:
                    site._loading_preset = False
            label = next(k for k, v in TRACK_MODELS.items() if v == scenario.track.model)
            self.track.model = label
            if scenario.track.preset is None:
                self.track.params.param.update(**scenario.track.param_dict())
            tr = scenario.train
            if tr.kind is not None:
                self.train.kind = next(k for k, v in TRAIN_KINDS.items() if v == tr.kind)
            else:
                self.train.param.update(custom=pd.DataFrame(
                    {"x": list(tr.positions), "load_kN": [p / 1e3 for p in tr.loads]}),
                    kind="custom")
            upd: dict[str, Any] = {"method": scenario.solver.method,
                                   "coupling": scenario.solver.coupling}
            if scenario.solver.f_max is not None:
                upd["f_max"] = scenario.solver.f_max
            if scenario.speeds:
                upd["speed_kmh"] = round(float(ms_to_kmh(scenario.speeds[0])), 9)
            self.param.update(**upd)
        finally:
            self._hold = False
        site._validate()
        self.validate()
