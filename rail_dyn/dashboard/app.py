"""The Panel app: ``create_app()`` composes one session's page (``panel serve app.py``).

Structure (Panel's DataStore / View pattern, see :mod:`rail_dyn.dashboard.store`):

- the input model :class:`~rail_dyn.dashboard.state.DashboardState` (no Panel) turns widget
  values into validated :class:`~rail_dyn.dashboard.store.Inputs` snapshots;
- the :class:`~rail_dyn.dashboard.store.DataStore` computes the complete result of the latest
  snapshot on a worker thread;
- the views (:mod:`rail_dyn.dashboard.views`) only render the store's latest complete result
  and tag each pane with its fingerprint.

``create_app`` only composes: sidebar cards, the notices, the verdict and the tabs of
:data:`TABS` (label, view class), in order. Another tab is one line in :data:`TABS`.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import holoviews as hv
import panel as pn
import param
from panel.io.state import set_curdoc

from . import bokeh_fixes, compute
from .heap import HEAP
from .state import DashboardState
from .store import DataStore
from .views.animation import AnimationView
from .views.base import StoreView, session_deferrer, session_dispatcher
from .views.exports import ExportsCard
from .views.ground import GroundView
from .views.headline import HeadlineView
from .views.lessons import LessonsView
from .views.measurements import MeasurementsView
from .views.sidebar import (
    SESSIONS,
    SESSIONS_LOCK,
    SiteCard,
    SpeedCard,
    StatusCard,
    TrackCard,
    TrainCard,
)
from .views.soil_model import SoilModelView
from .views.study import StudyView
from .views.teaching import TeachingLiveView

log = logging.getLogger("rail_dyn.dashboard")

ASSETS = Path(__file__).resolve().parents[2] / "assets"
LOGO = ASSETS / "logo.svg"

INTRO = """
**rail_dyn** predicts how a railway track deflects under a train on soft layered ground. When
the train speed approaches the speed of surface (Rayleigh) waves in the ground, the deflection
grows and becomes a wave train: the *critical speed*. Choose a site, a track and a train; drag
the speed; watch the plots. The *Lessons* tab has guided scenarios.
"""

TABS: list[tuple[str, type[StoreView]]] = [
    ("Live", TeachingLiveView),
    ("Animation", AnimationView),
    ("Study", StudyView),
    ("Lessons", LessonsView),
    ("Measurements", MeasurementsView),
    ("Ground", GroundView),
    ("Soil model", SoilModelView),
]
"""The main area's tabs in order: (label, view class); each class takes ``store=``."""

SIDEBAR: list[type[StoreView]] = [SiteCard, TrackCard, TrainCard, SpeedCard]
"""The input cards of the sidebar, in order (the export and status cards follow)."""

_WARMED = False


def _ensure_extension() -> None:
    if "tabulator" not in pn.extension._loaded_extensions:
        pn.extension("tabulator", notifications=True, sizing_mode="stretch_width")
    hv.extension("bokeh", logo=False)
    # Canvas, not WebGL: a few thousand points per line draw fast on canvas, and WebGL falls
    # back to slow software rendering in browsers without a GPU (headless, remote desktops).
    hv.renderer("bokeh").webgl = False


class Notices(StoreView):
    """Main-area notices: "plots not updated: invalid input" (naming the field), a failed
    computation and a failed user action (the details go to the server log).

    :meth:`callback_failed` is the session's ``pn.config.exception_handler``: whatever a
    widget callback raises is shown here with its message (a ``param`` bounds error names the
    parameter), never only in the server log."""

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.invalid = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                     css_classes=["rd-invalid"])
        self.failed = pn.pane.Alert(" ", alert_type="warning", visible=False,
                                    css_classes=["rd-compute-error"])
        self.action = pn.pane.Alert(" ", alert_type="danger", visible=False,
                                    css_classes=["rd-action-error"])
        self.store.param.watch(self._refresh, "error")
        self.store.param.watch(self._clear_action, "inputs")
        self._layout = pn.Column(self.invalid, self.failed, self.action,
                                 sizing_mode="stretch_width")
        self._refresh()

    def callback_failed(self, err: BaseException) -> None:
        """Show a failed action (Panel's exception handler of this session)."""
        log.error("dashboard action failed: %s: %s", type(err).__name__, err,
                  exc_info=(type(err), err, err.__traceback__))
        text = str(err).strip() or type(err).__name__
        self.action.param.update(
            object=f"That change was not applied — {text} (the last valid inputs and result "
                   "stay on screen).", visible=True)

    def _clear_action(self, *_: Any) -> None:
        if self.action.visible:
            self.action.visible = False

    def _refresh(self, *_: Any) -> None:
        errors = self.store.state.errors
        if errors:
            msgs = "; ".join(f"{group}: {msg}" for group, msg in errors.items())
            self.invalid.param.update(object=f"Plots not updated: invalid input — {msgs}",
                                      visible=True)
        else:
            self.invalid.visible = False
        self.failed.param.update(object=self.store.error or " ", visible=bool(self.store.error))

    def _on_inputs(self, event: param.parameterized.Event) -> None:
        self._refresh()


def create_app(state: DashboardState | None = None) -> pn.template.BaseTemplate:
    """Compose one session's page (call once per session; ``panel serve app.py``)."""
    global _WARMED
    _ensure_extension()
    if pn.config.nthreads:
        log.warning("served with --num-threads %s: Panel then handles one session's events "
                    "concurrently, and the dashboard's input model (param) is not thread-safe; "
                    "serve without it (the computations have their own worker threads)",
                    pn.config.nthreads)
    with SESSIONS_LOCK:
        first, _WARMED = not _WARMED, True
    if first:  # fill the shared cache for the default site as soon as the server starts
        compute.EXECUTOR.submit(warm)
    store = DataStore(state or DashboardState(), autostart=False,
                      dispatch=session_dispatcher(), defer=session_deferrer())
    with SESSIONS_LOCK:
        SESSIONS[id(store)] = store
    sidebar = [cls(store=store) for cls in SIDEBAR]
    tabs = {label: cls(store=store) for label, cls in TABS}
    downloads = ExportsCard(store=store)
    downloads.live = tabs["Live"]
    status = StatusCard(store=store)
    headline = HeadlineView(store=store)
    notices = Notices(store=store)

    doc = pn.state.curdoc

    def destroy(session_context: Any) -> None:
        # Panel keeps this session's exception handler (a method of ``notices``, which holds
        # the store) in a WeakKeyDictionary keyed by the document: a value that leads back to
        # the key is never released, so the handler goes with the session.
        with set_curdoc(doc):
            pn.config.exception_handler = None
        store.close()
        with SESSIONS_LOCK:
            SESSIONS.pop(id(store), None)
        for view in tabs.values():
            if hasattr(view, "destroy"):
                view.destroy()
        HEAP.note_session_closed()  # its page is garbage now, frozen at an idle pass

    if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
        pn.state.on_session_destroyed(destroy)
        # this session's handler (Panel keeps non-global config per session)
        pn.config.exception_handler = notices.callback_failed

    def start() -> None:  # compute after the page is served: no worker touches a plot mid-render
        if store.state.inputs is not None:
            store.submit(store.state.inputs)

    pn.state.onload(start)
    bokeh_fixes.install(pn.state.curdoc)
    template = pn.template.BootstrapTemplate(
        title="rail_dyn — track deflection at critical speed",
        logo=str(LOGO) if LOGO.exists() else None,
        favicon=str(LOGO) if LOGO.exists() else None,
        sidebar_width=420, header_background="#1f4e79",
        # No header spinner: Panel's busy indicator turns on and off around every widget event
        # (two property changes, each a message to the page and ~1 ms of session thread, four
        # per slider move) while the computations run on worker threads and never set it; the
        # status card's "computing…" and the panes' "updating…" tags say what is being done.
        busy_indicator=None)
    template.sidebar.extend([*sidebar, downloads, status])
    tab_bar = pn.Tabs(*tabs.items(), dynamic=True, sizing_mode="stretch_width")

    def follow_tabs(*_: Any) -> None:  # views with costly off-screen work wait until shown
        for i, view in enumerate(tabs.values()):
            if "shown" in view.param:
                view.shown = i == tab_bar.active

    tab_bar.param.watch(follow_tabs, "active")
    follow_tabs()
    template.main.extend([
        pn.pane.Markdown(INTRO, sizing_mode="stretch_width"), notices, headline, tab_bar])
    template.store = store  # for tests and benchmarks
    template.views = {"tabs": tabs, "sidebar": sidebar, "downloads": downloads,
                      "status": status, "headline": headline, "notices": notices,
                      "destroy": destroy, "start": start}
    return template


def warm() -> None:
    """Load (or compile) the soil kernels and fill the shared cache for the default site
    (server start: ``panel serve --setup rail_dyn/dashboard/warm_cache.py``)."""
    from ..soil.depth_block import warm_up as warm_depth_kernel
    from ..soil.kernel import warm_up
    from .store import Computation

    warm_up()
    warm_depth_kernel()  # the strain-compatible toggle's strain strips (rail_dyn.soil.depth_block)
    st = DashboardState()
    if st.inputs is not None:
        try:
            Computation(st.inputs).run()
        except Exception:  # warming is an optimisation: log, never fail the server
            log.exception("warming the default site failed")


__all__ = ["SIDEBAR", "TABS", "create_app", "warm"]
