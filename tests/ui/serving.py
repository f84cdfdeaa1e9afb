"""Start the real ``app.py`` with ``panel serve`` on a free port (browser tests, benchmarks).

Also the Chromium launch arguments for this closed network and the JavaScript snippets that read
plotted data back from the page's Bokeh documents. No Panel import.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
WARM_SETUP = ROOT / "rail_dyn" / "dashboard" / "warm_cache.py"
"""The ``--setup`` script of ``make serve``: compile/load the kernel, fill the default site."""
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]

# Read the arrays of the first ColumnDataSource that has all the given columns (per document).
JS_SOURCE_DATA = """(cols) => {
  const out = [];
  for (const doc of window.Bokeh.documents) {
    for (const m of doc.all_models) {
      if (m.data === undefined || m.selected === undefined) continue;
      const keys = Object.keys(m.data);
      if (cols.every(c => keys.includes(c))) {
        const d = {};
        for (const c of cols) d[c] = Array.from(m.data[c]);
        out.push(d);
      }
    }
  }
  return out;
}"""


REFRESH_SCREENSHOT = "RD_REFRESH_SCREENSHOT"
"""Set to 1 to have the browser tests write the README's screenshot, assets/dashboard.png."""


def screenshot_path(tmp_path: Path) -> Path:
    """Where a browser test writes the dashboard's screenshot: assets/dashboard.png (the
    README's) only when ``RD_REFRESH_SCREENSHOT=1``; otherwise the test's ``tmp_path``, so a
    test run leaves the tree clean."""
    refresh = os.environ.get(REFRESH_SCREENSHOT, "") == "1"
    return (ROOT / "assets" if refresh else tmp_path) / "dashboard.png"


class Server:
    """``python -m panel serve app.py --port 0 …`` as a subprocess; ``url`` once it runs.

    No ``--num-threads``: as ``make serve``, one session's widget events are processed in order
    on the event loop (the heavy work runs on the dashboard's own worker threads)."""

    def __init__(self, *extra: str, app: Path | None = None, timeout: float = 90.0):
        app = app or ROOT / "app.py"
        cmd = [sys.executable, "-m", "panel", "serve", str(app), "--port", "0",
               "--unused-session-lifetime", "2000",
               "--check-unused-sessions", "500", *extra]
        env = dict(os.environ, PYTHONUNBUFFERED="1", BOKEH_LOG_LEVEL="info")
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: list[str] = []
        self.port: int | None = None
        ready = threading.Event()

        def reader() -> None:
            for line in self.proc.stdout:
                self.lines.append(line)
                m = re.search(r"Bokeh app running at: http://localhost:(\d+)/", line)
                if m and self.port is None:
                    self.port = int(m.group(1))
                    ready.set()
            ready.set()

        threading.Thread(target=reader, daemon=True).start()
        if not ready.wait(timeout) or self.port is None:
            self.stop()
            raise RuntimeError("panel serve did not start:\n" + "".join(self.lines[-30:]))
        self.url = f"http://localhost:{self.port}/app"

    @property
    def log(self) -> str:
        return "".join(self.lines)

    def rss_mb(self) -> float:
        """Resident memory of the server process, MB (Linux /proc)."""
        with open(f"/proc/{self.proc.pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
        return float("nan")

    def stacks(self, wait_s: float = 2.0) -> str:
        """Every thread's Python stack in the server, printed by ``faulthandler`` on SIGUSR1
        (registered by ``warm_cache.py``): what a hung computation waits for."""
        if self.proc.poll() is not None:
            return f"(the server exited with {self.proc.returncode})"
        n = len(self.lines)
        os.kill(self.proc.pid, signal.SIGUSR1)
        t_end = time.monotonic() + wait_s
        while time.monotonic() < t_end:
            time.sleep(0.1)
        return "".join(self.lines[n:])

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def wait_until(predicate, timeout: float = 30.0, interval: float = 0.05):
    """Poll ``predicate()`` until truthy (returns it) or raise TimeoutError."""
    t_end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > t_end:
            raise TimeoutError("condition not met in time")
        time.sleep(interval)
