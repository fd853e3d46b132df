"""The replay page in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``), driven by selenium. Skipped, with the reason, where they are missing;
``.ci/run`` installs them.

What the page shows is read back from the page itself: the clock's text, the hover read-out
of a robot's position, the layers drawn and the canvas's pixels.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from baselines.evaluation.render import record_episodes, render_html

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
if os.environ.get("WISAR_REQUIRE_BROWSER") == "1":  # .ci/run: the browser test must run
    assert CHROMIUM and DRIVER, "WISAR_REQUIRE_BROWSER=1 but chromium or chromedriver is missing"
    import selenium.webdriver as webdriver
else:
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or DRIVER is None,
    reason="no headless browser: apt-get install -y chromium chromium-driver",
)
#: A folder for the compare view's screenshot as ``replay.jpg`` besides the test's own folder:
#: ``WISAR_REPLAY_SHOTS=docs/figures pytest tests/test_replay_browser.py`` refreshes the README's.
SHOTS = os.environ.get("WISAR_REPLAY_SHOTS")


@pytest.fixture(scope="module")
def driver() -> Iterator[Any]:
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1000",
              "--disable-dev-shm-usage"):  # fmt: skip
        opts.add_argument(a)
    opts.binary_location = CHROMIUM
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        yield d
    finally:
        d.quit()


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The paper's 19 robots on episode 0 (basic motion finds the person at step 100), alone
    and beside the non-probabilistic strategy."""
    root = tmp_path_factory.mktemp("replay")
    one, _ = record_episodes(["basic_motion"], progress=False)
    two, _ = record_episodes(["basic_motion", "nonprobabilistic"], progress=False)
    return {"one": (render_html(one, root / "one.html"), one),
            "two": (render_html(two, root / "two.html"), two)}  # fmt: skip


def _open(driver: Any, page: Path) -> float:
    """Open ``page`` and wait until it has drawn its terrain; the seconds it took."""
    driver.get_log("browser")  # drop earlier pages' messages
    t0 = time.perf_counter()
    driver.get(page.as_uri())
    while not driver.execute_script("return !!(window.wisarReplay && window.wisarReplay.ready)"):
        assert time.perf_counter() - t0 < 30, "the page never became ready"
        time.sleep(0.01)
    return time.perf_counter() - t0


def _state(driver: Any) -> dict[str, Any]:
    return driver.execute_script("return window.wisarReplay.state()")  # type: ignore[no-any-return]


def _pixels(driver: Any, k: int = 0) -> str:
    url = driver.execute_script(f"return document.getElementById('panel-{k}').toDataURL()")
    return hashlib.sha256(url.encode()).hexdigest()


def _errors(driver: Any) -> list[Any]:
    return [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]


def _slide_to(driver: Any, i: int) -> None:
    """Move the time slider to ``i`` with the keyboard, as a user would (Home, then arrows)."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    slider = driver.find_element(By.ID, "time")
    slider.send_keys(Keys.HOME)
    slider.send_keys(Keys.ARROW_RIGHT * i)


def test_the_page_plays_the_recording_exactly(driver: Any, pages: dict, tmp_path: Path) -> None:
    """No console error; at three times the clock reads the recorded time, and the hover
    read-out over robot 0 and over the person gives their recorded positions."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    page, doc = pages["one"]
    seconds = _open(driver, page)
    ep = doc["episodes"][0]
    n = len(ep["t_s"])
    ready_ms = driver.execute_script("return window.wisarReplay.readyMs")
    print(f"playable after {seconds:.2f} s (page's own clock: {ready_ms:.0f} ms)")
    assert _errors(driver) == []
    before = _state(driver)["panels"][0]["robots_cm"]
    for i in (n // 3, 2 * n // 3, n - 1):
        _slide_to(driver, i)
        state = _state(driver)
        assert state["index"] == i and state["panels"][0]["step"] == i
        assert state["clock"].startswith(f"t = {ep['t_s'][i]:.0f} s")
        assert driver.find_element(By.ID, "clock").text == state["clock"]
        assert state["panels"][0]["robots_cm"] == ep["robots_cm"][i]
        canvas = driver.find_element(By.ID, "panel-0")
        for what, xy in (("robot 0", ep["robots_cm"][i][:2]), ("person", ep["person_cm"][i])):
            x, y = driver.execute_script("return window.wisarReplay.toScreen(0, arguments[0], "
                                         "arguments[1])", xy[0] / 100, xy[1] / 100)  # fmt: skip
            rect = canvas.rect
            ActionChains(driver).move_to_element_with_offset(
                canvas, round(x - rect["x"] - rect["width"] / 2),
                round(y - rect["y"] - rect["height"] / 2),
            ).perform()  # fmt: skip
            tip = driver.find_element(By.ID, "tooltip").text
            if what == "person" and tip.startswith("robot"):
                continue  # a robot stands on the person (the find): the robot is read out
            assert tip == f"{what}: x = {xy[0] / 100:.2f} m, y = {xy[1] / 100:.2f} m"
    assert _state(driver)["panels"][0]["robots_cm"] != before  # the slider moved the robots
    assert _errors(driver) == []
    driver.save_screenshot(str(tmp_path / "replay.png"))


def test_play_pause_and_step(driver: Any, pages: dict) -> None:
    from selenium.webdriver.common.by import By

    _open(driver, pages["one"][0])
    driver.find_element(By.ID, "fwd").click()
    driver.find_element(By.ID, "fwd").click()
    driver.find_element(By.ID, "back").click()
    assert _state(driver)["index"] == 1
    driver.execute_script("document.getElementById('speed').value = '60'")
    driver.find_element(By.ID, "play").click()
    time.sleep(0.6)
    playing = _state(driver)
    assert playing["playing"] and playing["index"] > 5
    driver.find_element(By.ID, "play").click()
    paused = _state(driver)["index"]
    time.sleep(0.3)
    assert not _state(driver)["playing"] and _state(driver)["index"] == paused
    assert _errors(driver) == []


@pytest.mark.parametrize("layer", ["curves", "trails", "person", "clues"])
def test_each_toggle_hides_and_shows_its_layer(driver: Any, pages: dict, layer: str) -> None:
    """Unticked, the layer is not drawn and the picture changes; ticked again, the picture is
    the first one, pixel for pixel."""
    from selenium.webdriver.common.by import By

    _open(driver, pages["one"][0])
    driver.execute_script("window.wisarReplay.seek(80)")  # clues dropped and found by then
    shown = _state(driver)["panels"][0]["drawn"][layer]
    assert shown  # drawn: a count of curves, trails or clues, or True for the person
    first = _pixels(driver)
    box = driver.find_element(By.ID, f"show-{layer}")
    box.click()
    hidden = _state(driver)
    assert not hidden["layers"][layer] and not hidden["panels"][0]["drawn"][layer]
    assert _pixels(driver) != first
    box.click()
    assert _state(driver)["panels"][0]["drawn"][layer] == shown and _pixels(driver) == first
    assert _errors(driver) == []


def test_compare_shows_both_policies_on_one_clock(driver: Any, pages: dict,
                                                  tmp_path: Path) -> None:  # fmt: skip
    """Two panels, one per policy, each headed by its policy and outcome; the clock moves
    both; where one episode ended (the find), its panel holds its last instant."""
    from selenium.webdriver.common.by import By

    page, doc = pages["two"]
    _open(driver, page)
    heads = [h.text for h in driver.find_elements(By.CSS_SELECTOR, ".panel h2")]
    assert [h.split(" ")[0] for h in heads] == ["basic_motion", "nonprobabilistic"]
    for h, ep in zip(heads, doc["episodes"], strict=True):
        o = ep["outcome"]
        assert (f"found at t = {o['found_at_s']:.0f} s" if o["found"] else "not found") in h
    a, b = doc["episodes"]
    last = min(len(a["t_s"]), len(b["t_s"])) - 1
    _slide_to(driver, last)
    state = _state(driver)
    assert [p["robots_cm"] for p in state["panels"]] == [a["robots_cm"][last], b["robots_cm"][last]]
    assert state["panels"][0]["robots_cm"] != state["panels"][1]["robots_cm"]
    end = len(driver.execute_script("return window.wisarReplay.times")) - 1
    driver.execute_script(f"window.wisarReplay.seek({end})")
    steps = [p["step"] for p in _state(driver)["panels"]]
    assert steps == [len(a["t_s"]) - 1, len(b["t_s"]) - 1]
    assert _errors(driver) == []
    driver.save_screenshot(str(tmp_path / "compare.png"))
    if SHOTS:
        from PIL import Image

        driver.execute_script(f"window.wisarReplay.seek({2 * last // 3})")
        driver.save_screenshot(str(tmp_path / "shot.png"))
        with Image.open(tmp_path / "shot.png") as im:
            im.convert("RGB").save(Path(SHOTS) / "replay.jpg", quality=82, optimize=True)


def test_scrubbing_frame_rate_is_reported(driver: Any, pages: dict) -> None:
    """The frame rate of scrubbing, one seek per animation frame, 19 robots and both panels
    (reported, not asserted: a headless browser paces its frames as it likes)."""
    for name in ("one", "two"):
        _open(driver, pages[name][0])
        got = driver.execute_async_script(
            "const done = arguments[arguments.length - 1];"
            "window.wisarReplay.benchScrub(240).then(done);"
        )
        print(f"{name} panel(s): {got['fps']:.0f} frames/s, {got['draw_ms']:.2f} ms a seek")
        assert got["frames"] == 240 and got["draw_ms"] > 0
    assert _errors(driver) == []
