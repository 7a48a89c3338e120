"""The classroom pages in a real browser: Debian's chromium and chromium-driver, driven by selenium.

`jamkit view`'s page is opened from file:// (no server, no network), `jamkit lab`'s from its local
server. Every page load is checked for script errors twice over: a collector installed before any of
the page's scripts run (window.onerror, unhandled rejections, console.error) and chromium's own SEVERE
log entries. Numbers on the page are compared with the run's states.csv read here with the csv module,
and screenshots are decoded and must show the colours the page draws (not one flat colour).

Skipped, with the reason, only where /usr/bin/chromium or chromedriver is missing (``.ci/run`` installs
both: ``apt-get install chromium chromium-driver``). Marked slow (a browser start and a dozen page loads,
30-60 s on the shared machine): ``python -m pytest -m slow`` runs them, as ``.ci/run`` does.
"""

from __future__ import annotations

import csv
import io
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path(shutil.which("chromedriver") or "/usr/bin/chromedriver")
if not CHROMIUM.is_file() or not CHROMEDRIVER.is_file():
    pytest.skip(f"needs {CHROMIUM} and {CHROMEDRIVER} (apt-get install chromium chromium-driver)",
                allow_module_level=True)

from selenium import webdriver  # noqa: E402 - in the test extra: missing, it fails rather than skips
from selenium.common.exceptions import TimeoutException  # noqa: E402
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

from jamkit.lab import LabSchedule, start_lab  # noqa: E402
from jamkit.runs import RunParams, run_compression  # noqa: E402
from jamkit.view import COLOURS, write_view  # noqa: E402

pytestmark = pytest.mark.slow

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")

#: Installed before any script of a page runs: every error the page meets lands in window.__errors.
COLLECTOR = """
window.__errors = [];
window.addEventListener("error", function (e) { window.__errors.push("error: " + e.message); });
window.addEventListener("unhandledrejection", function (e) { window.__errors.push("rejection: " + e.reason); });
(function () { var orig = console.error; console.error = function () {
  window.__errors.push("console.error: " + Array.prototype.join.call(arguments, " ")); orig.apply(console, arguments);
}; })();
"""


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    options = Options()
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.add_argument("--window-size=1100,1000")
    options.binary_location = str(CHROMIUM)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(options=options, service=Service(str(CHROMEDRIVER)))
    d.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": COLLECTOR})
    yield d
    d.quit()


def page_errors(driver) -> list[str]:
    """Script errors of the page loaded last: the collector's and chromium's SEVERE log entries."""
    collected = driver.execute_script("return window.__errors || ['the error collector is missing'];")
    logged = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    return list(collected) + logged


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny real compression (N = 40, 7 states through jamming; under a second with numpy) and its page."""
    d = tmp_path_factory.mktemp("run") / "run"
    run_compression(d, RunParams(n=40, seed=2, rho_start=0.72, rho_end=0.90, d_rho=0.03, refine_jamming=False,
                                 kernel="numpy"), progress=False)
    return d, write_view(d, d / "view.html")


def states_csv(rundir: Path) -> dict[int, dict[str, float]]:
    """states.csv read independently of jamkit: index -> the row's numbers (empty cells as NaN)."""
    with open(rundir / "states.csv", newline="") as fh:
        return {int(r["index"]): {k: float(v) if v else float("nan") for k, v in r.items() if k != "relax_reason"}
                for r in csv.DictReader(fh)}


def open_view(driver, page: Path) -> None:
    """Load the page and wait until its player has shown a state (failing with the page's errors if not)."""
    driver.get(page.as_uri())
    try:
        WebDriverWait(driver, 20).until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-shown"))
    except TimeoutException:
        raise AssertionError(f"the page never showed a state; its errors: {page_errors(driver)}") from None


def select(driver, k: int) -> None:
    """Move the range to state k as a user does: set its value and dispatch an input event."""
    driver.execute_script("var r = document.getElementById('state'); r.value = String(arguments[0]);"
                          "r.dispatchEvent(new Event('input', {bubbles: true}));", k)


def text(driver, id_: str) -> str:
    return driver.find_element(By.ID, id_).text


def canvas_picture(driver, id_: str) -> str:
    """The canvas' content as a PNG data URL (equal strings: equal pictures)."""
    return driver.execute_script("return document.getElementById(arguments[0]).toDataURL('image/png');", id_)


def canvas_colour(driver, id_: str, hex_colour: str, tol: int = 2) -> tuple[int, float]:
    """How many pixels of the canvas are within ``tol`` of ``hex_colour`` (each channel) and their mean
    x (pixels), counted in the page (shipping a million numbers back is slow)."""
    rgb = [int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)]
    return tuple(driver.execute_script("""
        var c = document.getElementById(arguments[0]);
        var d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        var rgb = arguments[1], tol = arguments[2], n = 0, sx = 0;
        for (var i = 0; i < d.length; i += 4) {
          if (Math.abs(d[i] - rgb[0]) <= tol && Math.abs(d[i + 1] - rgb[1]) <= tol
              && Math.abs(d[i + 2] - rgb[2]) <= tol) { n += 1; sx += (i / 4) % c.width; }
        }
        return [n, n ? sx / n : -1];""", id_, rgb, tol))


def colour_pixels(img: np.ndarray, hex_colour: str, tol: int = 6) -> np.ndarray:
    """Mask of the pixels of ``img`` (H, W, >= 3, 0-255) within ``tol`` of ``hex_colour`` in each channel."""
    rgb = np.array([int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)])
    return np.all(np.abs(img[..., :3].astype(int) - rgb) <= tol, axis=-1)


def screenshot(driver) -> np.ndarray:
    """The window as an (H, W, 3) array of 0-255 values, decoded from chromium's PNG."""
    import matplotlib.image

    png = driver.get_screenshot_as_png()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(io.BytesIO(png), format="png")
    return np.round(img[..., :3] * 255).astype(int)


#: Pixels a colour must cover on a screenshot to count as drawn: more than the legend's swatches can
#: (a 0.9 em circle, ~15 px across, is ~180 px; two of a colour at most), far less than the disks of
#: one species in a 480 x 520 canvas.
DRAWN_PIXELS = 2000


def assert_not_blank(img: np.ndarray, colours: list[str]) -> None:
    """A real picture: many distinct colours, and each colour the page must draw covers DRAWN_PIXELS."""
    flat = img.reshape(-1, 3)
    distinct = len(np.unique(flat[:: 7], axis=0))
    assert distinct > 50, f"only {distinct} colours on the screenshot"
    assert flat.std(axis=0).min() > 10, "the screenshot is nearly one flat colour"
    for c in colours:
        assert colour_pixels(img, c).sum() > DRAWN_PIXELS, f"not enough {c} on the screenshot: nothing drawn"


# --- the test of the tests: the error check can fail -----------------------------------------------

def test_a_planted_script_error_is_caught(driver, tmp_path):
    # The defect every other load is checked against: a script that throws. Caught by both the collector
    # and chromium's log, so an empty list below means something.
    page = tmp_path / "broken.html"
    page.write_text("<!DOCTYPE html><html><body><script>noSuchFunction();</script></body></html>")
    driver.get(page.as_uri())
    errors = page_errors(driver)
    assert any("noSuchFunction" in e for e in errors) and len(errors) >= 2, errors


# --- jamkit view ------------------------------------------------------------------------------------

def test_view_loads_from_file_without_script_errors_or_network(driver, run):
    rundir, page = run
    open_view(driver, page)
    assert page_errors(driver) == []
    # nothing was fetched: no script, style, image or font came from anywhere
    assert driver.execute_script("return performance.getEntriesByType('resource').length;") == 0
    assert driver.find_element(By.ID, "state").get_attribute("type") == "range"


def test_the_range_selects_the_state_and_its_numbers(driver, run):
    # Defects: the numbers of another state (an off-by-one between range and states), a packing not
    # redrawn, a cursor that does not move with the state, Delta rho_V from another reference.
    rundir, page = run
    rows = states_csv(rundir)
    open_view(driver, page)
    n = int(driver.find_element(By.ID, "state").get_attribute("max")) + 1
    assert n == len(rows) == 7
    pictures, cursor_x = {}, {}
    for k in (n - 1, 0, 3, n - 1):
        select(driver, k)
        index = int(text(driver, "state-index"))
        want = rows[index]
        assert index == k  # every state of this run is saved, so the k-th saved state has index k
        assert abs(float(text(driver, "rho_v")) - want["rho_v"]) <= 0.5e-5 + 1e-12
        assert abs(float(text(driver, "z")) - want["z"]) <= 0.5e-3 + 1e-12
        assert float(text(driver, "p_star")) == pytest.approx(want["p_star"], rel=5e-4, abs=1e-300)
        assert float(text(driver, "delta_rho_v")) == pytest.approx(want["delta_rho_v"], rel=5e-4)
        picture = canvas_picture(driver, "packing")
        if k in pictures:
            assert picture == pictures[k], "the same state drawn twice differs"
        pictures[k] = picture
        count, cursor_x[k] = canvas_colour(driver, "curve-p", COLOURS["cursor"])
        assert count > 20, "no cursor on the P* curve"
    assert pictures[0] != pictures[n - 1], "the packing was not redrawn"
    # the cursor moves right with Delta rho_V (states 0 < 3 < 6 are in increasing Delta rho_V)
    assert cursor_x[0] < cursor_x[3] < cursor_x[n - 1]
    assert page_errors(driver) == []


def test_play_advances_and_pause_stops(driver, run):
    # Defects: play that does not start a timer, pause that does not stop it.
    _, page = run
    open_view(driver, page)
    select(driver, 0)
    driver.find_element(By.ID, "play").click()
    WebDriverWait(driver, 10).until(lambda d: int(d.find_element(By.ID, "state").get_attribute("value")) >= 2)
    driver.find_element(By.ID, "pause").click()
    shown = "return [document.getElementById('state').value, document.getElementById('state-index').textContent];"
    stopped = driver.execute_script(shown)  # one read: the range and the state it shows, between two ticks
    assert stopped[0] == stopped[1]  # every state of this run is saved: the k-th has index k
    time.sleep(1.2)  # more than two periods of the page's 2 states per second
    assert driver.execute_script(shown) == stopped
    assert page_errors(driver) == []


def test_the_view_screenshot_shows_the_packing(driver, run):
    _, page = run
    open_view(driver, page)
    select(driver, 6)  # the densest state: both species and force lines
    assert_not_blank(screenshot(driver), [COLOURS["small"], COLOURS["big"], COLOURS["force"]])


def test_a_periodic_run_draws_its_images_clipped_to_the_box(driver, tmp_path):
    # Defect: the clip path or the dashed outline of a periodic box breaking the drawing (a script
    # error, or nothing drawn). Disks that cross the box edge are drawn as clipped images.
    d = tmp_path / "periodic"
    run_compression(d, RunParams(n=40, seed=3, boundary="periodic", rho_start=0.80, rho_end=0.90, d_rho=0.05,
                                 refine_jamming=False, kernel="numpy"), progress=False)
    open_view(driver, write_view(d))
    assert page_errors(driver) == []
    select(driver, 2)
    for colour in (COLOURS["small"], COLOURS["big"], COLOURS["force"]):
        assert canvas_colour(driver, "packing", colour)[0] > DRAWN_PIXELS, f"no {colour} in the periodic box"


# --- jamkit lab -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lab():
    with start_lab(schedule=LabSchedule(rho_start=0.72, rho_end=0.90, d_rho=0.03, kernel="numpy")) as server:
        yield server


def fill(driver, n: str, mu: str) -> None:
    """Type N and mu into the form (value + input event: send_keys costs seconds here) and press compress."""
    driver.execute_script("for (var k = 0; k < 2; k++) { var box = document.getElementById(arguments[k][0]);"
                          "box.value = arguments[k][1]; box.dispatchEvent(new Event('input', {bubbles: true})); }",
                          ["n", n], ["mu", mu])
    driver.find_element(By.ID, "compress").click()


def test_the_lab_compresses_and_shows_the_states(driver, lab):
    # Defects: states not drawn as they arrive, numbers missing, the table not filled.
    driver.get(lab.url)
    assert page_errors(driver) == []
    fill(driver, "20", "0.5")
    WebDriverWait(driver, 60).until(lambda d: d.find_element(By.ID, "status").text.startswith("done"))
    rows = driver.find_elements(By.CSS_SELECTOR, "#states-table tbody tr")
    assert len(rows) == 7 and text(driver, "status") == "done: 7 states"
    cells = [float(c.text) for c in rows[-1].find_elements(By.TAG_NAME, "td")]
    assert cells[0] == 6 and cells[1] == pytest.approx(0.90, abs=0.5e-5)
    assert float(text(driver, "rho_v")) == cells[1] and float(text(driver, "p_star")) > 0
    assert float(text(driver, "z")) > 0 and text(driver, "message") == ""
    for curve in ("curve-p", "curve-z"):  # the curves so far, with the cursor at the last state
        assert canvas_colour(driver, curve, COLOURS["cursor"])[0] > 20, f"no cursor on {curve}"
    assert page_errors(driver) == []
    assert_not_blank(screenshot(driver), [COLOURS["small"], COLOURS["big"], COLOURS["force"]])


def test_a_bad_n_shows_a_message_on_the_page(driver, lab):
    # Defect: a bad value failing silently (nothing on the page) or as a traceback.
    driver.get(lab.url)
    fill(driver, "5", "0")
    WebDriverWait(driver, 20).until(lambda d: d.find_element(By.ID, "message").text)
    message = text(driver, "message")
    assert "N must be a whole number of disks from 10 to 2000" in message and "Traceback" not in message
    assert driver.find_elements(By.CSS_SELECTOR, "#states-table tbody tr") == []
    assert driver.find_element(By.ID, "compress").is_enabled()
    fill(driver, "40", "eleven")
    WebDriverWait(driver, 20).until(lambda d: "friction" in d.find_element(By.ID, "message").text)
    # the 400 answers are logged by chromium as failed loads; no script error besides them
    assert [e for e in page_errors(driver) if "status of 400" not in e] == []
