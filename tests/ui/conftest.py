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


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed browser test reports the server's threads' stacks and its log's end: a hang in
    CI (a computation that never finishes) is then diagnosable from the report alone."""
    outcome = yield
    report = outcome.get_result()
    srv = getattr(item, "funcargs", {}).get("server")
    if report.when == "call" and report.failed and isinstance(srv, Server):
        report.sections.append(("server threads at the failure", srv.stacks()))
        report.sections.append(("server log (end)", srv.log[-6000:]))
