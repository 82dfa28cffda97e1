"""``ddmr app`` driven in a real browser: headless Chromium (Debian's ``chromium`` package)
through Playwright, against the app served on a free loopback port in a thread.

Without Dash, Playwright or Chromium these tests skip and say which is missing; in CI (the
environment variable ``CI`` set, as .ci/run does) they fail instead. They save screenshots (with
``DDMR_APP_SCREENSHOTS=1``, the ones docs/app.md shows: docs/images/app-*.png) and print the
measured redraw time that docs/performance.md reports."""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest

import ddmr
from ddmr.app import runs

ROOT = Path(__file__).resolve().parents[1]
# the screenshots go to a temporary directory, or with DDMR_APP_SCREENSHOTS=1 to the ones
# docs/app.md shows (so that a test run leaves the checkout as it was)
IMAGES = (ROOT / "docs" / "images" if os.environ.get("DDMR_APP_SCREENSHOTS") == "1"
          else Path(tempfile.mkdtemp(prefix="ddmr-app-screenshots-")))
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FINAL = re.compile(r"final position error ([-+0-9.e]+) m")
REDRAW_GOAL_S = 0.3  # docs/performance.md's goal for a 10 s run
REDRAW_LIMIT_S = 2.0  # what this test fails beyond (a shared CI machine is slower than a desk)


def _require_dash() -> None:
    try:
        import dash  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("CI must install the app extra: pip install '.[app]'")
        pytest.skip("dash is not installed (pip install '.[app]')")


def test_the_cli_does_not_import_dash():
    code = "import sys, ddmr.cli; print('dash' in sys.modules, 'plotly' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]


def test_a_port_in_use_is_a_users_mistake():
    import socket

    _require_dash()
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        out = subprocess.run([sys.executable, "-m", "ddmr", "app", "--port", str(port)],
                             capture_output=True, text=True, timeout=120,
                             env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert out.returncode == 2, out.stderr
    assert out.stderr == (f"error: cannot listen on 127.0.0.1:{port}: Address already in use "
                          f"(pick another --port or --host)\n")


def test_the_form_becomes_overrides_and_keeps_a_presets_motors():
    from ddmr.app import form

    controller = {"outer": "kanayama", "inner": "pid",
                  "gains": {"outer": {"k_x": 4}, "inner": {"ki": "2.5"}}}
    fields = {"scenario": "thesis-circle", "preset": "turtlebot3-burger", "x": 0.5,
              "theta": "", "anti_windup": "conditional", "actuators": True}
    items = form.overrides_for(fields, controller)
    assert items[:3] == ['robot.preset="turtlebot3-burger"', "actuators={}",
                         'controller.outer={law = "kanayama"}']
    assert "controller.inner.ki=2.5" in items and "initial.x=0.5" in items
    assert not any(i.startswith("initial.theta") for i in items)
    scenario = form.scenario_for(fields, controller)
    assert scenario.controller.outer.k_x == 4.0 and scenario.controller.inner.ki == 2.5
    assert scenario.controller.anti_windup == "conditional" and scenario.initial.x == 0.5
    from ddmr.config.presets import preset_tables
    motor = preset_tables("turtlebot3-burger")["actuators"]["motor"]
    assert scenario.actuators.motor.gear_ratio == motor["gear_ratio"] != 30.0  # not the default
    with pytest.raises(ddmr.UserError, match="gain pid.kp: enter a value"):
        form.scenario_for(fields, {**controller, "gains": {"inner": {"kp": None}}})


def _missing() -> str | None:
    for module, extra in (("dash", "pip install '.[app]'"), ("playwright", "pip install '.[app]'")):
        try:
            __import__(module)
        except ImportError:
            return f"{module} is not installed ({extra})"
    if not os.path.exists(CHROMIUM):
        return f"Chromium not found at {CHROMIUM} (apt-get install chromium)"
    return None


@pytest.fixture(scope="module")
def browser():
    reason = _missing()
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser tests: {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def url(browser):
    from werkzeug.serving import make_server

    from ddmr.app.server import create_app

    logging.getLogger("werkzeug").setLevel(logging.ERROR)
    server = make_server("127.0.0.1", 0, create_app().server, threaded=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}/"
    server.shutdown()
    thread.join(10)


@pytest.fixture
def page(browser, url):
    page = browser.new_page(viewport={"width": 1400, "height": 1100}, accept_downloads=True)
    page.set_default_timeout(120_000)  # a first run of a pairing compiles it
    page.goto(url)
    _wait_final(page, "a", None)
    yield page
    page.close()


def _gain(ctl: str, part: str, law: str, name: str) -> str:
    ident = json.dumps({"ctl": ctl, "law": law, "name": name, "part": part, "type": "gain"},
                       sort_keys=True, separators=(",", ":"))
    return f"[id='{ident}']"


ALPHA = _gain("a", "outer", "thesis-gftsm", "rotational.alpha")


def _final(page, ctl: str = "a") -> float:
    match = FINAL.search(page.text_content(f"#final-{ctl}") or "")
    assert match, page.text_content("#summary")
    return float(match.group(1))


def _wait_final(page, ctl: str, old: str | None) -> str:
    page.wait_for_function(
        "([id, old]) => { const t = document.getElementById(id)?.textContent || '';"
        " return t.includes('final position error') && t !== old; }",
        arg=[f"final-{ctl}", old])
    return page.text_content(f"#final-{ctl}")


def _set(page, selector: str, value: str) -> None:
    page.fill(selector, value)
    page.press(selector, "Enter")


def _curve(page, graph: str) -> str:
    return page.get_attribute(f"#{graph} .scatterlayer .trace path.js-line", "d")


def _choose(page, dropdown: str, option: str) -> None:
    page.click(f"#{dropdown}")
    page.get_by_role("option", name=option, exact=True).click()


def test_a_gain_change_redraws_and_changes_the_final_error(page):
    before_text, before_curve = page.text_content("#final-a"), _curve(page, "graph-errors")
    before = _final(page)
    _set(page, ALPHA, "2")
    _wait_final(page, "a", before_text)
    after = _final(page)
    assert after != before and after > 0
    page.wait_for_function("([sel, old]) => document.querySelector(sel)?.getAttribute('d') !== old",
                           arg=["#graph-errors .scatterlayer .trace path.js-line", before_curve])
    assert _curve(page, "graph-errors") != before_curve
    assert page.text_content("#message") == ""
    IMAGES.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(IMAGES / "app-main.png"), full_page=True)


def test_two_controllers_side_by_side(page):
    _choose(page, "outer-b", "kanayama")
    _choose(page, "inner-b", "pid")
    text = _wait_final(page, "b", "")
    assert text.startswith("B kanayama+pid")
    assert page.locator(_gain("b", "outer", "kanayama", "k_x")).input_value() == "5"
    assert _final(page, "b") != _final(page, "a")
    page.keyboard.press("Escape")
    names = page.eval_on_selector_all("#graph-path .legendtext",
                                      "els => els.map(e => e.textContent)")
    assert names == ["reference", "A thesis-gftsm+gftsmc-qr", "B kanayama+pid"]
    page.screenshot(path=str(IMAGES / "app-compare.png"), full_page=True)


def test_the_downloaded_toml_gives_the_final_error_the_page_reports(page, tmp_path):
    shown = page.text_content("#final-a")
    for selector, value in ((ALPHA, "7.5"), ("#x", "0.2")):  # one change, one redraw, at a time
        _set(page, selector, value)
        shown = _wait_final(page, "a", shown)
    with page.expect_download() as info:
        page.click("#download-toml-button")
    path = tmp_path / "scenario-a.toml"
    info.value.save_as(path)
    scenario = ddmr.load_scenario(path)
    assert scenario.controller.outer.rotational.alpha == 7.5 and scenario.initial.x == 0.2
    metrics = ddmr.compute_metrics(ddmr.simulate(scenario))
    assert f"{metrics['final_position_error']:.6e}" == FINAL.search(shown).group(1)
    # and through the command line, as a user would run the downloaded file
    run = subprocess.run([sys.executable, "-m", "ddmr", "run", str(path), "--no-figures",
                          "--quiet", "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    assert summary["metrics"]["final_position_error"] == metrics["final_position_error"]
    with page.expect_download() as info:
        page.click("#download-csv-button")
    csv = tmp_path / "result-a.csv"
    info.value.save_as(csv)
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("t,x,y,theta") and len(lines) == 1 + scenario.sim.n_steps + 1


def test_a_bad_gain_shows_a_message_not_a_traceback(page):
    shown = page.text_content("#final-a")
    _set(page, ALPHA, "-1")
    page.wait_for_function("document.getElementById('message').textContent.startsWith('error')")
    message = page.text_content("#message")
    assert "controller.outer.rotational.alpha" in message and "greater than 0" in message
    assert "Traceback" not in page.content()
    assert page.text_content("#final-a") == shown  # the last good run stays on the page
    _set(page, ALPHA, "5")
    page.wait_for_function("document.getElementById('message').textContent === ''")


def test_the_sweep_runs_each_real_gain_up_and_down(page):
    page.click("#sweep-button")
    page.wait_for_selector("#sweep-rows tbody tr")
    rows = page.locator("#sweep-rows tbody tr")
    n_real = 12 + 14  # thesis-gftsm's 12 gains, gftsmc-qr's 16 less rho (integer) and variant
    assert rows.count() == 1 + 2 * n_real
    first = rows.nth(1).locator("td").all_text_contents()
    assert first[:3] == ["outer.rotational.alpha", "0.8", "4"]
    page.screenshot(path=str(IMAGES / "app-sweep.png"), full_page=True)


_OBSERVE = """() => {
  window.__redraw = {};
  document.addEventListener('keydown', e => {
    if (e.key === 'Enter') { window.__redraw = {t0: performance.now()}; } }, true);
  // observe the whole page and keep the changes inside a graph: Dash may replace a graph's
  // element after the first render, and an observer on the old element would see nothing
  const inGraph = '#graph-path, #graph-errors, #graph-drive, #graph-sliding';
  const seen = new MutationObserver(records => {
    if (records.some(r => (r.target.nodeType === 1 ? r.target : r.target.parentElement)
                            ?.closest(inGraph))) { window.__redraw.t1 = performance.now(); } });
  seen.observe(document.body, {subtree: true, childList: true, attributes: true,
                               characterData: true});
}"""


def _server_ms() -> float:
    """Median server time [ms] of the main callback's work for the same change."""
    import time

    from ddmr.app import callbacks, form

    values = [None] * len(form.FIELDS)
    values[0] = "thesis-circle"
    values += ["thesis-gftsm", "gftsmc-qr", "", ""]
    times = []
    for _ in range(9):
        t0 = time.perf_counter()
        callbacks.update(values, [], [])
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1000.0


def test_the_redraw_after_a_change_is_measured(page, browser):
    """From the key that commits a gain to the last change of the figures' DOM, 10 s run, one
    controller; median of 9 changes (printed, for docs/performance.md)."""
    page.evaluate(_OBSERVE)
    times = []
    for value in ("4", "6", "4.5", "5.5", "3", "7", "3.5", "6.5", "5"):
        old = page.text_content("#final-a")
        _set(page, ALPHA, value)
        _wait_final(page, "a", old)
        # polled on a timer, not on animation frames: headless Chromium may stop those for a
        # page it deems idle, and the wait then never re-checks (t0, t1 are the page's own clock)
        try:
            page.wait_for_function("() => window.__redraw.t1 && performance.now() - "
                                   "window.__redraw.t1 > 250 && window.__redraw.t1 > "
                                   "window.__redraw.t0", polling=50, timeout=30_000)
        except Exception:
            state = page.evaluate("() => [window.__redraw, performance.now()]")
            raise AssertionError(f"no quiet redraw after alpha = {value}: {state}") from None
        redraw = page.evaluate("() => window.__redraw")
        times.append((redraw["t1"] - redraw["t0"]) / 1000.0)
    median = statistics.median(times)
    if os.environ.get("DDMR_APP_TIMINGS"):  # benchmarks/bench_app.py: docs/performance.md
        Path(os.environ["DDMR_APP_TIMINGS"]).write_text(json.dumps({
            "seconds": times, "median": median, "t_final": 10.0, "points": runs.POINTS,
            "controller": "thesis-gftsm+gftsmc-qr", "browser": browser.version,
            "server_ms": _server_ms()}))
    print(f"\nredraw after a change, 10 s run: median {median * 1000:.0f} ms over {len(times)}"
          f" changes (min {min(times) * 1000:.0f}, max {max(times) * 1000:.0f} ms; goal "
          f"{REDRAW_GOAL_S * 1000:.0f} ms)")
    assert 0.0 < median < REDRAW_LIMIT_S
