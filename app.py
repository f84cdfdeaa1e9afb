"""Entry point of the dashboard: ``panel serve app.py`` (``make serve``)."""

from rail_dyn.dashboard.app import create_app

create_app().servable(title="rail_dyn")
