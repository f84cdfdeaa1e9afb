"""Browser tests: the real app.py served by ``panel serve`` and Debian's headless Chromium."""

from __future__ import annotations

import pytest
from serving import CHROMIUM, CHROMIUM_ARGS, WARM_SETUP, Server


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    return {**browser_type_launch_args, "executable_path": CHROMIUM, "args": CHROMIUM_ARGS}


@pytest.fixture(scope="session")
def browser_context_args(browser_context_args):
    return {**browser_context_args, "viewport": {"width": 1500, "height": 1150},
            "accept_downloads": True}


@pytest.fixture(scope="session")
def server():
    srv = Server("--setup", str(WARM_SETUP), timeout=400.0)
    yield srv
    srv.stop()
