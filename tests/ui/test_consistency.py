"""Consistency of the served dashboard: after any sequence of user actions, every pane shows the
result of the inputs on screen, and that result is the public API's.

A seeded random driver runs :data:`N_SEQUENCES` sequences of 1–3 actions on the real ``app.py``
in headless Chromium (layer edits, add/remove layer, presets, track-model switches, EI changes,
Winkler on/off, lessons, a custom train, speed moves, scenario uploads). The actions of a
sequence are fired back to back, faster than a computation takes. The same actions are replayed
on an offline :class:`~rail_dyn.dashboard.state.DashboardState` (the expected inputs). After each
sequence settles, the test asserts

1. the inputs on screen are the replayed ones (``.rd-inputs-fp`` = offline fingerprint);
2. every result pane's tag (``.rd-fp``) carries that fingerprint and is "current";
3. the verdict's critical speed equals ``rd.critical_speed(...).sweep`` of the replayed inputs
   and the plotted DAF curve equals ``rd.speed_sweep`` at the plotted speeds (public API).

The core checks (:func:`check_daf_curve`, :func:`check_verdict`) need no fingerprint, so they
also run against the old dashboard (see the issue-9 report: they fail there).
"""

from __future__ import annotations

import json
import math
import os
import random
import time
from pathlib import Path

import numpy as np
import pytest
from serving import JS_SOURCE_DATA

import rail_dyn as rd
from rail_dyn import scenario
from rail_dyn.dashboard.lessons import LESSONS
from rail_dyn.dashboard.state import TRACK_MODELS, DashboardState
from rail_dyn.solvers import SolverInputError
from rail_dyn.units import kmh_to_ms

pytestmark = [pytest.mark.ui, pytest.mark.timeout(3600)]  # a hang guard (a loaded machine)

N_SEQUENCES = int(os.environ.get("RD_CONSISTENCY_SEQUENCES", "30"))
"""Random action sequences (≥ 30 in CI; the variable only shortens local debugging runs)."""
SEED = int(os.environ.get("RD_CONSISTENCY_SEED", "20261216"))
"""The driver's seed (fixed in CI; the variable lets a local run try other sequences)."""
PRESETS = ("ledsgaard", "homogeneous_clay", "peat_over_sand")
CS_CHOICES = (36.0, 41.0, 47.0)      # few values: repeated soils hit the shared cache
H_CHOICES = (2.0, 3.0)
SPEEDS_KMH = (70.0, 120.0, 160.0, 185.0, 230.0)
EI_CHOICES = (40e6, 80e6, 160e6)
SPEED_QUIET_S = 5.0
"""s: a slider action's speed is read once handle and typed speed have agreed this long on one
value after the page settled (longer than the server's late answer to a release, 4.3 s seen)."""
SETTLED_QUIET_S = 1.5
"""s: the page counts as settled once idle and current this long without a change (longer
than the 50 ms delay of the "updating…" marks and an action's trip to the server)."""
DAF_RTOL = 2e-3
"""Relative tolerance of the plotted DAF (float32 on the wire, speeds read back in km/h)."""


# ------------------------------------------------------------------------------- page access
def status(page) -> dict:
    return json.loads(page.locator(".rd-status-data").get_attribute("data-status"))


def settle(page, expected: str | None = None, timeout_s: float = 420.0) -> dict:
    """Wait until the page is idle and shows the latest inputs' result (and, with
    ``expected``, until its inputs have that fingerprint: the actions have all arrived),
    without a change for :data:`SETTLED_QUIET_S`.

    The quiet matters when a sequence ends on the inputs it started from (an edit, then the
    preset that undoes it): the page satisfies the rest before the actions' events have even
    reached the server, and their "updating…" marks come after."""
    t_end = time.monotonic() + timeout_s
    since, seen = None, None
    while time.monotonic() < t_end:
        s = status(page)
        ok = not s["busy"] and s["result"] == s["inputs"] and expected in (None, s["inputs"])
        tags = pane_tags(page) if ok else []
        ok = ok and bool(tags) and all(t["state"] == "current" and t["fp"] == s["inputs"]
                                       for t in tags)
        now = time.monotonic()
        state = (s["inputs"], s["result"], s["updates"])
        if not ok or state != seen:
            since, seen = (now if ok else None), state
        elif now - since >= SETTLED_QUIET_S:
            return s
        page.wait_for_timeout(150)
    raise TimeoutError(f"the dashboard did not settle: {status(page)} {pane_tags(page)}")


def pane_tags(page) -> list[dict]:
    """The freshness tag of every rendered result pane."""
    return page.evaluate("""() => {
        const out = [];
        const walk = (root) => root.querySelectorAll('*').forEach(el => {
            if (el.classList && el.classList.contains('rd-fp')) out.push(el);
            if (el.shadowRoot) walk(el.shadowRoot);
        });
        walk(document);
        return out.map(e => ({pane: e.dataset.pane, fp: e.dataset.fp, state: e.dataset.state}));
    }""")


def daf_curve(page) -> tuple[np.ndarray, np.ndarray]:
    """The plotted DAF curve: speeds (km/h) and DAF, read from the page's Bokeh data."""
    data = [d for d in page.evaluate(JS_SOURCE_DATA, ["v", "daf"]) if len(d["v"]) > 5]
    assert data, "no DAF curve on the page"
    return np.asarray(data[0]["v"], float), np.asarray(data[0]["daf"], float)


def verdict(page) -> dict:
    return json.loads(page.locator(".rd-verdict").get_attribute("data-verdict"))


# ------------------------------------------------------------------------------- core checks
def offline_critical(inputs):
    """``rd.critical_speed`` of ``inputs`` (None when it finds no resonance)."""
    from rail_dyn.dashboard.compute import critical_n_speeds  # the dashboard's grid size

    try:
        return rd.critical_speed(inputs.soil, inputs.track, inputs.train,
                                 coupling=inputs.coupling, f_max=inputs.f_max,
                                 n_speeds=critical_n_speeds(inputs))
    except SolverInputError:
        return None


def check_daf_curve(page, inputs) -> float:
    """The plotted DAF curve equals ``rd.speed_sweep`` of ``inputs`` at the plotted speeds;
    returns the worst relative difference."""
    v_kmh, daf = daf_curve(page)
    ref = rd.speed_sweep(inputs.soil, inputs.track, inputs.train, kmh_to_ms(v_kmh),
                         coupling=inputs.coupling, f_max=inputs.f_max)
    expected = ref["daf"].to_numpy()
    rel = float(np.max(np.abs(daf - expected) / np.abs(expected)))
    assert rel <= DAF_RTOL, f"DAF curve differs from the API's by {rel:.2e} (relative)"
    return rel


def check_verdict(page, inputs, crit) -> None:
    """The verdict's critical speed is the API's refined sweep maximum; the line speed ratio
    is the line speed over it."""
    v = verdict(page)
    assert v["critical_speed"] == pytest.approx(crit.sweep, rel=1e-9)
    assert v["ratio"] == pytest.approx(inputs.speed / crit.sweep, rel=1e-9)
    v_kmh, daf = daf_curve(page)
    assert abs(v_kmh[int(np.argmax(daf))] - crit.sweep * 3.6) <= 2.0


# ------------------------------------------------------------------------------- actions
class Driver:
    """Performs one action on the page and replays it on the offline input model."""

    def __init__(self, page, tmp: Path, rng: random.Random) -> None:
        self.page, self.tmp, self.rng = page, tmp, rng
        self.st = DashboardState()
        self.n_files = 0
        self.log: list[str] = []

    # helpers
    def _select(self, css: str, label: str) -> None:
        self.page.locator(f"{css} select").select_option(label=label)

    def _live_tab(self) -> None:
        # a click that lands while the page re-renders (a lesson sets every input) can be
        # lost: click until the Live tab's panes are on the page
        for _ in range(5):
            self.page.locator(".bk-tab", has_text="Live").first.click()
            try:
                self.page.locator('.rd-fp[data-pane="snapshot"]').wait_for(timeout=15_000)
                return
            except Exception:  # noqa: BLE001 - Playwright's timeout: click again
                continue
        raise AssertionError("the Live tab did not open")

    def _edit_cell(self, row: int, field: str, value: float) -> None:
        text = f"{value:g}"
        for _ in range(3):  # a click that lands while the table re-renders is lost: retry
            cell = self.page.locator(f".rd-layers .tabulator-row >> nth={row}").locator(
                f'.tabulator-cell[tabulator-field="{field}"]')
            cell.click()
            editor = cell.locator("input")
            try:
                editor.fill(text, timeout=2000)
                editor.press("Enter")
            except Exception:
                continue
            if cell.text_content().strip() == text:
                return
        raise AssertionError(f"could not edit row {row} {field}")

    # actions: each returns a description
    def edit_layer(self) -> str:
        site = self.st.site
        n = len(site.layers)
        row = self.rng.randrange(n)
        if self.rng.random() < 0.7 or n == 1 or row == n - 1:
            field, value = "cs", self.rng.choice(CS_CHOICES)
            if value * 1.8 > site.layers.loc[row, "cp"]:
                value = min(CS_CHOICES)
        else:
            field, value = "thickness", self.rng.choice(H_CHOICES)
        self._edit_cell(row, field, value)
        df = site.layers.copy()
        df.loc[row, field] = value
        site.layers = df
        return f"layer {row + 1} {field}={value:g}"

    def add_layer(self) -> str:
        self.page.locator(".rd-add-layer button").click()
        self.st.site.add_layer()
        return "add layer"

    def remove_layer(self) -> str:
        self.page.locator(".rd-remove-layer button").click()
        self.st.site.remove_layer()
        return "remove layer"

    def _await_shown(self, css: str, expected: str, timeout_s: float = 60.0) -> None:
        """Wait until the select or button group ``css`` shows ``expected``, as a user would
        see it before picking. Right after another action the server's update of that widget
        may not have reached the page yet, and picking what it still shows is no change at
        all (seed 1: an edit, then the preset it had left, stayed the edit)."""
        t_end = time.monotonic() + timeout_s
        while (shown := self._shown(css)) != expected:
            if time.monotonic() > t_end:
                raise AssertionError(f"{css} shows {shown!r}, never {expected!r}")
            self.page.wait_for_timeout(50)

    def _shown(self, css: str) -> str:
        """The option a select shows, or the label of a button group's active button (the
        widgets live in shadow roots: Playwright's locators reach into them, a query
        selector of the host does not)."""
        select = self.page.locator(f"{css} select")
        if select.count():
            return select.evaluate("el => el.options[el.selectedIndex].text").strip()
        return self.page.locator(f"{css} .bk-btn.bk-active").first.text_content().strip()

    def preset(self) -> str:
        name = self.rng.choice([p for p in PRESETS if p != self.st.site.preset])
        self._await_shown(".rd-preset", self.st.site.preset)
        self._select(".rd-preset", name)
        self.st.site.preset = name
        return f"preset {name}"

    def track_model(self) -> str:
        # every model: Model 3's critical speed takes ~1.6 s on Ledsgaard and ~19 s on the
        # lightly damped Winkler bed (its compiled receptance since session 19; 48 s before)
        label = self.rng.choice([m for m in TRACK_MODELS if m != self.st.track.model])
        self._await_shown(".rd-track-model", self.st.track.model)
        self._select(".rd-track-model", label)
        self.st.track.model = label
        return f"track {TRACK_MODELS[label]}"

    def ei(self) -> str:
        value = self.rng.choice([e for e in EI_CHOICES if e != self.st.track.params.EI])
        box = self.page.locator(".rd-track-fields input").first
        box.fill(f"{value:.0f}")
        box.press("Enter")
        self.st.track.params.EI = value
        return f"EI={value:g}"

    def winkler(self) -> str:
        new = "layered" if self.st.site.foundation == "winkler" else "winkler"
        self._await_shown(".rd-foundation", self.st.site.foundation)
        self.page.locator(".rd-foundation").get_by_role("button", name=new).click()
        self.st.site.foundation = new
        return f"ground {new}"

    def lesson(self) -> str:
        self.page.locator(".bk-tab", has_text="Lessons").first.click()
        # the lesson select keeps showing the last lesson after later edits, and picking the
        # lesson it shows is no change (seed 1, sequence 28): a user picks another one
        self.page.locator(".rd-lesson select").wait_for(timeout=30_000)
        shown = self._shown(".rd-lesson")
        key = self.rng.choice([k for k, lesson in LESSONS.items() if lesson.title != shown])
        self._select(".rd-lesson", LESSONS[key].title)
        self.st.apply_scenario(LESSONS[key].step(0).scenario)
        self._live_tab()
        return f"lesson {key}"

    def custom_train(self) -> str:
        n = self.rng.choice((2, 4, 6))
        rows = "\n".join(f"{3.0 * i:g},{self.rng.choice((100, 150, 180))}" for i in range(n))
        data = f"x,load\n{rows}\n".encode()
        self.n_files += 1
        path = self.tmp / f"train{self.n_files}.csv"
        path.write_bytes(data)
        self.page.locator(".rd-train-upload input[type=file]").set_input_files(str(path))
        self.st.train.set_custom_csv(data)
        return f"custom train {n} axles"

    def speed_keys(self) -> str:
        handle = self.page.locator(".rd-speed .noUi-handle").first
        handle.focus()
        key = self.rng.choice(("ArrowRight", "ArrowLeft"))
        for _ in range(self.rng.randrange(1, 6)):
            self.page.keyboard.press(key)
        self.page.wait_for_timeout(300)  # the last throttled release reaches the server
        shown = self._consistent_speed(handle)
        self.st.speed_kmh = shown
        return f"slider {shown:g}"

    def _consistent_speed(self, handle, timeout_s: float = 120.0) -> float:
        """The speed on screen once the slider's handle and the typed line speed agree, and
        still agree on the same value after the page has settled and :data:`SPEED_QUIET_S`
        without any change: a handle that shows one speed while another is computed is a
        failure. The server's answer to a release (the typed box, the handle's resync) can
        reach the page seconds after the release while the server is busy with an upload's
        new case (seen: 4.3 s, the page showing the upload's speed meanwhile); a pair read
        before it arrives is not the speed in use. Agreeing means within 1e-6 km/h (the
        handle snaps to its 1 km/h steps, an uploaded speed converted from m/s can be
        120.00000000000001); the typed box has every digit."""
        box = self.page.locator(".rd-speed-typed input")
        t_end = time.monotonic() + timeout_s
        last, since, settled = None, time.monotonic(), False
        while True:
            pair = (float(handle.get_attribute("aria-valuenow")), float(box.input_value()))
            agree = abs(pair[0] - pair[1]) <= 1e-6
            if pair != last:
                last, since, settled = pair, time.monotonic(), False
            elif agree and not settled:
                # settling has its own budget: a speed move right after a track-model switch
                # waits for that model's new case (Model 2: 216 s seen on a loaded machine)
                settle(self.page)
                settled, since = True, time.monotonic()
                t_end = since + timeout_s
            elif agree and time.monotonic() - since >= SPEED_QUIET_S:
                return pair[1]
            if time.monotonic() > t_end:
                raise AssertionError(f"the speed handle shows {pair[0]:g} km/h but the typed "
                                     f"line speed is {pair[1]:g} km/h")
            self.page.wait_for_timeout(150)

    def speed_typed(self) -> str:
        value = self.rng.choice([v for v in SPEEDS_KMH if v != self.st.speed_kmh])
        box = self.page.locator(".rd-speed-typed input")
        box.fill(f"{value:g}")
        box.press("Enter")
        self.st.speed_kmh = value
        return f"typed {value:g}"

    def upload(self) -> str:
        other = DashboardState(speed_kmh=self.rng.choice(SPEEDS_KMH))
        other.site.preset = self.rng.choice(PRESETS)
        other.train.kind = self.rng.choice(("X2000 axles", "X2000 bogies"))
        text = scenario.dumps(other.to_scenario())
        self.n_files += 1
        path = self.tmp / f"scenario{self.n_files}.toml"
        path.write_text(text)
        self.page.locator(".rd-up-toml input[type=file]").set_input_files(str(path))
        self.st.apply_scenario(scenario.loads(text))
        return f"upload {other.site.preset} {other.speed_kmh:g} km/h"

    def choices(self) -> list:
        layered = self.st.site.foundation == "layered"
        acts = [self.track_model, self.winkler, self.speed_keys, self.speed_typed,
                self.lesson, self.custom_train, self.upload]
        if layered:  # the site inputs are disabled on a Winkler bed
            acts += [self.preset, self.edit_layer, self.edit_layer, self.add_layer]
            if len(self.st.site.layers) > 2:
                acts.append(self.remove_layer)
        if self.st.track.model_key == "model1":
            acts.append(self.ei)
        return acts

    def sequence(self) -> list[str]:
        done = []
        for _ in range(self.rng.randrange(1, 4)):
            done.append(self.rng.choice(self.choices())())
        return done


def test_every_pane_shows_the_inputs_on_screen(page, server, tmp_path):
    rng = random.Random(SEED)
    page.goto(server.url, timeout=180_000)
    page.locator(".rd-verdict").wait_for(timeout=240_000)
    driver = Driver(page, tmp_path, rng)
    settle(page, driver.st.inputs.fingerprint)
    worst = 0.0
    crit_cache: dict[str, object] = {}
    t0 = time.monotonic()
    for i in range(N_SEQUENCES):
        t_seq = time.monotonic()
        actions = driver.sequence()
        expected = driver.st.inputs
        where = f"sequence {i} {actions}"
        assert driver.st.errors == {}, where
        try:
            settle(page, expected.fingerprint)
        except TimeoutError as err:
            raise AssertionError(f"{where}: the inputs on screen never became the replayed "
                                 f"ones ({expected.fingerprint}): {err}\nserver log (end):\n"
                                 f"{server.log[-4000:]}") from None
        tags = pane_tags(page)
        names = {t["pane"] for t in tags}
        assert {"snapshot", "history", "spectrum", "daf", "peaks", "dispersion", "headline",
                "speed_info"} <= names, where
        assert all(t["fp"] == expected.fingerprint and t["state"] == "current" for t in tags), \
            f"{where}: {tags}"
        key = expected.fingerprint
        if key not in crit_cache:
            crit_cache[key] = offline_critical(expected)
        crit = crit_cache[key]
        if crit is not None:
            check_verdict(page, expected, crit)
        worst = max(worst, check_daf_curve(page, expected))
        driver.log.append(f"{i}: {actions} → {expected.fingerprint} "
                          f"(settled after {time.monotonic() - t_seq:.1f} s)")
        print(driver.log[-1], flush=True)
    print(f"\n{N_SEQUENCES} sequences in {time.monotonic() - t0:.0f} s; worst DAF difference "
          f"{worst:.1e}\n" + "\n".join(driver.log))
    assert math.isfinite(worst)
