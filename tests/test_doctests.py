"""The examples in the public docstrings run (doctest) and print what they say."""

import doctest
import importlib

import pytest

MODULES = ["rail_dyn.units", "rail_dyn.sweeps", "rail_dyn.scenario", "rail_dyn.presets",
           "rail_dyn.trains", "rail_dyn.dispersion", "rail_dyn.counters", "rail_dyn.studies",
           "rail_dyn.track.fields", "rail_dyn.track.registry"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_the_modules_with_examples_have_some():
    finder = doctest.DocTestFinder()
    counts = {n: sum(len(t.examples) for t in finder.find(importlib.import_module(n)))
              for n in MODULES}
    with_examples = {n for n, c in counts.items() if c}
    assert {"rail_dyn.units", "rail_dyn.sweeps", "rail_dyn.scenario", "rail_dyn.track.fields",
            "rail_dyn.track.registry", "rail_dyn.presets", "rail_dyn.dispersion"} <= with_examples
