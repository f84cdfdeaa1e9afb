"""Views of the dashboard: ``pn.viewable.Viewer`` classes that render a
:class:`~rail_dyn.dashboard.store.DataStore` (each has ``store = param.ClassSelector(DataStore)``).

- :mod:`.base` — :class:`StoreView` and the per-pane freshness tag (fingerprint, "updating…");
- :mod:`.sidebar` — site, track, train, speed/solver and status cards (inputs);
- :mod:`.headline` — the verdict (governing critical speed, margin, line speed);
- :mod:`.live` — the live plots; :mod:`.study` — the parameter study;
- :mod:`.downloads`, :mod:`.player`, :mod:`.guided`, :mod:`.measured` — exports, animation,
  lessons and measurements as they were before the restructure (issue 9B replaces them).
"""
