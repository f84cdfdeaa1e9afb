"""The Panel dashboard: param state (:mod:`.state`, no Panel import), views and the app factory
(:mod:`.app`, imports Panel). ``panel serve app.py`` runs :func:`rail_dyn.dashboard.app.create_app`.
"""
