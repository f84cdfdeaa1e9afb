"""Thesis reproduction reports (``rail-dyn reproduce article1|article2``): one self-contained
HTML page (Bokeh, inline resources) plus PNG files, each figure with the thesis's statement and
the values rail_dyn computes now."""

from __future__ import annotations

__all__ = ["REPORTS"]

REPORTS = {"article1": "rail_dyn.reports.article1", "article2": "rail_dyn.reports.article2"}
