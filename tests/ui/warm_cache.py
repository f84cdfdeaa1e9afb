"""``panel serve --setup`` script of the browser tests: fill the shared cache for the default
site before the server accepts sessions (no Panel object is created here; ``--warm`` would run
app.py outside a session, after which Panel served its stylesheets from the CDN)."""

from rail_dyn.dashboard.app import warm

warm()
