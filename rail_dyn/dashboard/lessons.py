"""Guided scenarios ('lessons') for teaching the critical-speed phenomenon (Article II).

A lesson is a short sequence of steps; each step is a complete, immutable set of inputs (a
:class:`rail_dyn.scenario.Scenario`, the public scenario API) plus the text to read while it is
on screen. The dashboard's lesson view applies a step's scenario to the inputs and shows the
text; *next* / *previous* move through the steps. No Panel import: lessons are data, tested
without a server.

The numbers quoted in the texts (Rayleigh speeds in km/h) are computed from the presets when the
text is built, so a change of a preset cannot leave a lesson quoting stale values.
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import presets
from .. import scenario as sc
from ..units import kmh_to_ms, ms_to_kmh

X2000_AXLES = sc.TrainSpec(kind="axle")


@dataclass(frozen=True)
class LessonStep:
    """One step of a lesson: the inputs (a scenario; its single speed is the line speed, m/s),
    the typed speed in km/h (kept exactly as written, for the speed box), and the text."""

    title: str
    text: str
    scenario: sc.Scenario
    speed_kmh: float

    @property
    def site_preset(self) -> str | None:
        """The site preset of this step (None for a Winkler bed)."""
        return self.scenario.site.preset

    @property
    def shows_ledsgaard_measurements(self) -> bool:
        """True only on the Ledsgaard site: the peak plot overlays its measurements there and
        nowhere else (the clay lesson shows the clay site's curves only)."""
        return self.site_preset == "ledsgaard"


@dataclass(frozen=True)
class Lesson:
    """A titled sequence of :class:`LessonStep` s (at least one)."""

    key: str
    title: str
    summary: str
    steps: tuple[LessonStep, ...]

    def __post_init__(self) -> None:
        if not self.steps:
            raise ValueError(f"lesson {self.key!r} needs at least one step")

    @property
    def explanation(self) -> str:
        """The whole lesson as one text: its summary and every step's text, in order."""
        return " ".join([self.summary, *(f"{i}. {st.title}: {st.text}"
                                         for i, st in enumerate(self.steps, start=1))])

    def step(self, index: int) -> LessonStep:
        """Step ``index`` (0-based), clamped to the first/last step."""
        return self.steps[min(max(int(index), 0), len(self.steps) - 1)]


def model1(EI: float = 80e6) -> sc.TrackSpec:
    """Model 1 (Article I Table 2) with bending stiffness ``EI`` (N·m²)."""
    return sc.MODEL1_REFERENCE.with_param("EI", float(EI))


def step(title: str, text: str, *, speed_kmh: float, site: sc.SiteSpec,
         track: sc.TrackSpec | None = None) -> LessonStep:
    """A lesson step on ``site`` with Model 1 (or ``track``), the X2000 axles, the moving
    solver, at ``speed_kmh`` (km/h)."""
    scen = sc.Scenario(site=site, track=track or model1(), train=X2000_AXLES,
                       speeds=(kmh_to_ms(speed_kmh),), solver=sc.SolverSpec(method="moving"),
                       name=title)
    return LessonStep(title, text, scen, float(speed_kmh))


def rayleigh_kmh(site: str, layer: int = 0) -> float:
    """Rayleigh-wave speed (km/h) of layer ``layer`` of preset ``site`` (exact root)."""
    return float(ms_to_kmh(presets.site(site).wave_speeds()[layer].cr))


def _clay() -> Lesson:
    site = sc.SiteSpec(preset="homogeneous_clay")
    cr = rayleigh_kmh("homogeneous_clay")
    speeds = [round(f * cr) for f in (0.3, 0.7, 0.9, 1.0)]
    return Lesson("clay", "Speed approaching c_R on homogeneous clay",
                  f"One Rayleigh speed, c_R ≈ {cr:.0f} km/h; step the speed up towards it.",
                  (step("Quasi-static", f"At {speeds[0]} km/h (0.3 c_R) the deflection is a "
                        "quasi-static trough under each bogie, symmetric about the axles; the "
                        "DAF is close to 1.", speed_kmh=speeds[0], site=site),
                   step("0.7 c_R", f"At {speeds[1]} km/h (0.7 c_R) the troughs deepen and "
                        "start to lean behind the axles; the DAF curve begins to climb.",
                        speed_kmh=speeds[1], site=site),
                   step("0.9 c_R", f"At {speeds[2]} km/h (0.9 c_R) upward motion appears ahead "
                        "of and between the bogies and a wave tail trails the train (Article "
                        "II). In the dispersion diagram the speed line nears the Rayleigh "
                        "line.", speed_kmh=speeds[2], site=site),
                   step("At c_R", f"At {speeds[3]} km/h the train moves at the Rayleigh speed: "
                        "the DAF is near its maximum and the response is a wave train behind "
                        "the load. Only damping bounds it.", speed_kmh=speeds[3], site=site)))


def _peat() -> Lesson:
    layered = sc.SiteSpec(preset="peat_over_sand")
    sand = sc.SiteSpec(preset="homogeneous_sand")
    cr_sand = rayleigh_kmh("homogeneous_sand")
    cr_peat = rayleigh_kmh("peat_over_sand", 0)
    v = round(0.55 * cr_sand)
    return Lesson("peat", "2 m peat over sand",
                  "A soft crust over stiff ground is dispersive: compare with sand alone.",
                  (step("Layered ground", f"2 m of peat (c_R ≈ {cr_peat:.0f} km/h) over sand "
                        f"(c_R ≈ {cr_sand:.0f} km/h). The fundamental mode's phase velocity "
                        "falls from c_R(sand) at long wavelengths towards c_R(peat) at short "
                        f"ones. At {v} km/h (0.55 c_R of the sand) Article II finds the DAF "
                        "peak; see where the speed line touches the modal curve.",
                        speed_kmh=v, site=layered),
                   step("Sand alone", f"The same {v} km/h on homogeneous sand: far below its "
                        "Rayleigh speed, the DAF stays near 1 — the crust roughly doubles the "
                        "amplification.", speed_kmh=v, site=sand)))


def _winkler() -> Lesson:
    springs = sc.SiteSpec(winkler_k=50e6)
    clay = sc.SiteSpec(preset="homogeneous_clay")
    return Lesson("winkler", "Winkler foundation versus half-space",
                  "Springs carry no waves: their only critical speed is the beam's.",
                  (step("Winkler bed", "Independent springs, k = 50 MN/m². Their only critical "
                        "speed is that of the beam on springs, v_cr = (4kEI/m²)^¼ ≈ 300 km/h for "
                        "Model 1. At 170 km/h the deflection is almost static. Pin this case.",
                        speed_kmh=170.0, site=springs),
                   step("Half-space", "Homogeneous clay at the same 170 km/h (0.95 c_R): the "
                        "half-space amplifies strongly, the springs did not. Compare with the "
                        "pinned Winkler curve: a spring bed misses the soil's critical speed.",
                        speed_kmh=170.0, site=clay)))


def _embankment() -> Lesson:
    site = sc.SiteSpec(preset="ledsgaard")
    return Lesson("embankment", "A stiffer embankment",
                  "Raise the embankment's bending stiffness tenfold at Ledsgaard, 185 km/h.",
                  (step("EI = 80 MN·m²", "Ledsgaard at 185 km/h with the thesis embankment "
                        "(EI = 80 MN·m²). Pin this case before the next step.",
                        speed_kmh=185.0, site=site, track=model1(80e6)),
                   step("EI = 800 MN·m²", "Ten times stiffer: the beam spreads the load over a "
                        "longer wavelength, which the soft crust carries faster, so the "
                        "amplification drops (Article II: larger EI lowers the DAF).",
                        speed_kmh=185.0, site=site, track=model1(800e6))))


def _ledsgaard() -> Lesson:
    site = sc.SiteSpec(preset="ledsgaard")
    return Lesson("ledsgaard", "Ledsgaard: compare with the measurements",
                  "The X2000 test train at the Ledsgaard site (Sweden), 70 and 185 km/h.",
                  (step("70 km/h", "At 70 km/h the measured track moved down 6.4 mm and barely "
                        "up (Madshus & Kaynia 2000). The peak plot shows the measured extremes; "
                        "the Measurements tab the whole traces.", speed_kmh=70.0, site=site),
                   step("185 km/h", "At 185 km/h the measured track moved −10.9 / +6.5 mm: the "
                        "train ran above the soft clay's Rayleigh speed. Compare the computed "
                        "peaks with the markers.", speed_kmh=185.0, site=site),
                   step("200 km/h", "The thesis quotes +6 … −15 mm at 200 km/h.",
                        speed_kmh=200.0, site=site)))


LESSONS: dict[str, Lesson] = {lesson.key: lesson for lesson in
                              (_clay(), _peat(), _winkler(), _embankment(), _ledsgaard())}
"""Lessons by key, in the order the lesson view lists them."""

__all__ = ["LESSONS", "Lesson", "LessonStep", "model1", "rayleigh_kmh", "step"]
