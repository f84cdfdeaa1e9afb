"""Guided scenarios ('lessons') for teaching the critical-speed phenomenon.

Each lesson sets the dashboard's inputs (a function of :class:`DashboardState`) and shows a short
explanation of what to watch. No Panel import.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .state import DashboardState


@dataclass(frozen=True)
class Lesson:
    title: str
    explanation: str
    apply: Callable[[DashboardState], None]


def _homogeneous_clay(st: DashboardState) -> None:
    st.site.param.update(foundation="layered", preset="homogeneous_clay")
    st.track.model = "Model 1 (beam)"
    st.train.kind = "X2000 axles"
    st.param.update(method="moving", speed_kmh=145.0)


def _peat_over_sand(st: DashboardState) -> None:
    st.site.param.update(foundation="layered", preset="peat_over_sand")
    st.track.model = "Model 1 (beam)"
    st.train.kind = "X2000 axles"
    st.param.update(method="moving", speed_kmh=300.0)


def _winkler(st: DashboardState) -> None:
    st.site.param.update(foundation="winkler", winkler_k=50e6)
    st.track.model = "Model 1 (beam)"
    st.train.kind = "X2000 axles"
    st.param.update(method="moving", speed_kmh=170.0)


def _stiff_embankment(st: DashboardState) -> None:
    st.site.param.update(foundation="layered", preset="ledsgaard")
    st.track.model = "Model 1 (beam)"
    st.track.params.EI = 800e6
    st.train.kind = "X2000 axles"
    st.param.update(method="moving", speed_kmh=185.0)


def _ledsgaard(st: DashboardState) -> None:
    st.site.param.update(foundation="layered", preset="ledsgaard")
    st.track.model = "Model 1 (beam)"
    st.track.params.EI = 80e6
    st.train.kind = "X2000 axles"
    st.param.update(method="moving", speed_kmh=185.0)


LESSONS: dict[str, Lesson] = {
    "clay": Lesson(
        "Speed approaching c_R on homogeneous clay",
        "Homogeneous clay has one Rayleigh speed, c_R ≈ 179 km/h. The speed is set to 145 km/h "
        "(0.8 c_R). **Drag the speed slider** from 50 km/h up to 180 km/h: below ≈ 0.7 c_R the "
        "deflection is a quasi-static trough under each bogie; between 0.7 and 0.9 c_R the DAF "
        "climbs steeply, upward motion appears and a wave tail trails the train (Article II). "
        "Watch the speed line in the dispersion diagram approach the Rayleigh line.",
        _homogeneous_clay),
    "peat": Lesson(
        "2 m peat over sand",
        "A soft 2 m peat crust over stiff sand (c_R,sand ≈ 573 km/h). The layered ground is "
        "dispersive: the fundamental mode's phase velocity falls from c_R(sand) at long "
        "wavelengths towards c_R(peat) ≈ 110 km/h at short ones. Article II finds the DAF peak "
        "near 0.5–0.6 c_R(sand), about twice the homogeneous-sand DAF. **Compare** the DAF curve "
        "with the homogeneous-sand preset, and look where the speed line touches the modal "
        "curve in the dispersion diagram.",
        _peat_over_sand),
    "winkler": Lesson(
        "Winkler foundation versus half-space",
        "The ground is replaced by independent springs (k = 50 MN/m²). A spring bed carries no "
        "waves, so its only critical speed is that of the beam on springs, "
        "v_cr = (4kEI/m²)^¼ ≈ 300 km/h for Model 1 — far above the ≈ 180 km/h of the clay "
        "it might be calibrated to. **Switch the ground model** to 'layered' and the preset to "
        "homogeneous clay at the same speed: the half-space amplifies, the springs do not. A "
        "spring bed misses the soil's critical speed.",
        _winkler),
    "embankment": Lesson(
        "A stiffer embankment",
        "Ledsgaard at 185 km/h with the embankment bending stiffness raised tenfold "
        "(EI = 800 MN·m² instead of 80). A stiffer beam spreads the load over a longer "
        "wavelength, which the soft crust carries faster: the amplification drops (Article II: "
        "larger EI lowers the DAF). **Change EI** back to 80e6 N·m² and compare the peaks and "
        "the DAF curve.",
        _stiff_embankment),
    "ledsgaard": Lesson(
        "Ledsgaard: compare with the measurements",
        "The Ledsgaard site (Sweden) with the X2000 test train. The peak plot overlays the "
        "measured extremes (70 km/h: −6.4/+0.05 mm; 185 km/h: −10.9/+6.5 mm, Madshus & Kaynia "
        "2000; thesis: 0…−6 mm at 70 km/h, +6…−15 mm at 200 km/h). **Move the speed** between "
        "70 and 200 km/h and compare the computed peaks with the measured ones.",
        _ledsgaard),
}
