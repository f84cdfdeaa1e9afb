"""Views of the dashboard: ``pn.viewable.Viewer`` classes that render a
:class:`~rail_dyn.dashboard.store.DataStore` (each has ``store = param.ClassSelector(DataStore)``).

- :mod:`.base` — :class:`StoreView` and the per-pane freshness tag (fingerprint, "updating…");
- :mod:`.sidebar` — site, track, train, speed/solver and status cards (inputs);
- :mod:`.headline` — the verdict (governing critical speed, margin, line speed);
- :mod:`.live` — the live plots; :mod:`.study` — the parameter study;
- :mod:`.teaching` — the Live tab with Pin and presenter mode; :mod:`.player`,
  :mod:`.animation` — the train passing and the automatic speed sweep; :mod:`.lessons` —
  guided scenarios in steps; :mod:`.measurements` — Ledsgaard and uploaded traces;
  :mod:`.exports` — report, CSV and TOML; :mod:`.ground` — the field beside the track.
"""
