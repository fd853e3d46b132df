"""The replay page's data: a ``wisar-replay`` recording holds what the simulation did (to the
centimetre), reads back checked field by field, stays small, and ``wisar-render --html`` writes
it as one self-contained page (the page itself is driven in a browser in
``tests/test_replay_browser.py``)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import wisar_env
from baselines import make_policy
from baselines.evaluate import evaluate
from baselines.evaluation.episodes import episode_grid, run_episode
from baselines.evaluation.render import main, record_episodes, render_html
from wisar_env.viz.recording import check_recording, read_recording
from wisar_env.viz.replay import replay_html

SHORT = {"time_limit_s": 600.0}  # 20 steps of 30 s


@pytest.fixture(scope="module")
def pair() -> tuple[dict[str, Any], list[Any]]:
    return record_episodes(["basic_motion", "random"], scenario="tiny", overrides=SHORT,
                           episode=1, n_speeds=2, n_directions=2, progress=False)  # fmt: skip


def test_the_recording_is_the_simulation_to_the_centimetre(pair: tuple[dict, list]) -> None:
    """Replaying the episode step by step gives the recorded robots, person and clock, and the
    results are wisar-eval's."""
    doc, results = pair
    ref = evaluate(["basic_motion", "random"], scenario="tiny", overrides=SHORT, n_speeds=2,
                   n_directions=2, progress=False)  # fmt: skip
    assert results == [r for r in ref if r.index == 1]
    for ep, name in zip(doc["episodes"], ["basic_motion", "random"], strict=True):
        env = wisar_env.parallel_env(scenario="tiny", **SHORT)
        spec = episode_grid(env.unwrapped.config.target.person_speed_pdf, 2, 2)[1]
        seen: list[tuple[float, np.ndarray, np.ndarray]] = []

        def grab(e: Any, seen: list = seen) -> None:
            s = e.unwrapped.world.snapshot()
            seen.append((s.t_s, s.robots_m.copy(), s.target_m.copy()))

        run_episode(env, make_policy(name), spec, on_step=grab)
        assert ep["t_s"] == [t for t, _, _ in seen]
        robots = np.array(ep["robots_cm"]).reshape(len(seen), -1, 2) / 100.0
        np.testing.assert_allclose(robots, [r for _, r, _ in seen], rtol=0, atol=0.005)
        np.testing.assert_allclose(np.array(ep["person_cm"]) / 100.0, [p for _, _, p in seen],
                                   rtol=0, atol=0.005)  # fmt: skip
        assert ep["title"]["seed"] == spec.seed and ep["outcome"]["steps"] == len(seen) - 1
    a, b = doc["episodes"]
    assert a["person_cm"][0] == b["person_cm"][0]  # one person for both policies
    assert a["map"]["terrain"] == b["map"]["terrain"] == 0 and len(doc["terrains"]) == 1


def test_the_curves_are_each_prediction_of_the_episode(pair: tuple[dict, list]) -> None:
    """A prediction per version of the curves; each step points at the one in force, whose
    contours are closed polylines through the control points' region at the model's levels."""
    ep = pair[0]["episodes"][0]
    of = ep["prediction_of_step"]
    assert of[0] == 0 and of == sorted(of) and of[-1] == len(ep["predictions"]) - 1
    pred = wisar_env.parallel_env(scenario="tiny").unwrapped.config.prediction
    levels = list(pred.levels)
    for p in ep["predictions"]:
        assert p["levels"] == levels
        outer = np.array(p["contours_dm"][-1]).reshape(-1, 2) / 10.0
        inner = np.array(p["contours_dm"][0]).reshape(-1, 2) / 10.0
        origin = np.array(p["origin_cm"]) / 100.0
        r_out, r_in = (np.hypot(*(c - origin).T).mean() for c in (outer, inner))
        assert r_out > r_in  # the 100 % curve lies outside the 10 % one
        assert all(len(row) == 2 * pred.n_rays for row in p["points_cm"])  # a point per ray


def test_a_full_episode_of_19_robots_stays_under_5_mb(tmp_path: Path) -> None:
    """The paper's team over a whole episode (basic motion misses episode 26's person: all 240
    steps, as in docs/data/policies.jsonl.gz)."""
    doc, (res,) = record_episodes(["basic_motion"], episode=26, progress=False)
    assert not res.found and len(doc["episodes"][0]["t_s"]) == 241
    page = render_html(doc, tmp_path / "r.html")
    size = page.stat().st_size
    print(f"19 robots, 241 instants: page {size / 1e6:.2f} MB")
    assert size <= 5_000_000


def test_the_page_inlines_everything(pair: tuple[dict, list]) -> None:
    """No script, style, image or font is fetched: the page has no src= or href= to anything
    but data URIs, and the recording inside it parses back to the document."""
    doc = pair[0]
    page = replay_html(doc)
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", page)
    assert "http://" not in page and "https://" not in page
    data = re.search(r'<script type="application/json" id="wisar-data">(.*?)</script>', page, re.S)
    assert data is not None and json.loads(data.group(1)) == doc


def test_bad_recordings_are_refused_naming_the_field(pair: tuple[dict, list],
                                                     tmp_path: Path) -> None:  # fmt: skip
    doc = pair[0]
    cases = [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d["episodes"][0].pop("robots_cm"), "robots_cm"),
        (lambda d: d["episodes"][0]["robots_cm"][3].append(1), "robots_cm[3]"),
        (lambda d: d["episodes"][0]["t_s"].reverse(), "t_s"),
        (lambda d: d["episodes"][0].update(found_step=10**6), "found_step"),
        (lambda d: d["episodes"][0]["map"].update(terrain=5), "map.terrain"),
        (lambda d: d["episodes"][0]["prediction_of_step"].__setitem__(0, 99), "prediction_of_step"),
        (lambda d: d["episodes"][0]["predictions"][0].update(levels=[0.5, 1.5]), "levels"),
        (lambda d: d.update(episodes=[]), "episodes"),
        (lambda d: d["episodes"][0]["outcome"].update(found=True, found_at_s=None), "found_at_s"),
        (lambda d: d["episodes"][0]["title"].pop("target_speed_mps"), "target_speed_mps"),
        (lambda d: d["episodes"][0]["title"].update(seed="0"), "title.seed"),
        (lambda d: d["episodes"][0].update(clues={}), "clues"),
        (lambda d: d["episodes"][0]["t_s"].__setitem__(1, float("nan")), "t_s"),
    ]
    for spoil, field in cases:
        bad = copy.deepcopy(doc)
        spoil(bad)
        with pytest.raises(ValueError, match=re.escape(field)):
            check_recording(bad)
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        read_recording(path)
    text = json.dumps(doc, separators=(",", ":"))
    assert '"t_s":[' in text
    path.write_text(text.replace('"t_s":[', '"t_s":[NaN,', 1))
    with pytest.raises(ValueError, match="NaN"):  # JSON's non-standard constants are refused
        read_recording(path)


def test_a_placeholder_in_a_name_is_left_as_it_is(pair: tuple[dict, list]) -> None:
    """The page is filled in one pass: a policy named like a placeholder stays that name."""
    doc = copy.deepcopy(pair[0])
    doc["episodes"][0]["title"]["policy"] = "__JS__ <b>x</b>"
    page = replay_html(doc)
    assert "<title>wisar_env replay: __JS__ &lt;b&gt;x&lt;/b&gt; vs random on tiny" in page
    assert page.count("window.wisarReplay = {") == 1  # the script is inlined once


def test_cli_writes_the_page_and_the_recording_and_reads_it_back(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    page, rec = tmp_path / "r.html", tmp_path / "r.json"
    base = ["--scenario", "tiny", "--set", "time_limit_s=600", "--speeds", "2", "--directions",
            "2", "--episode", "1", "--no-progress"]  # fmt: skip
    assert main([*base, "--html", str(page), "--compare", "basic_motion", "random",
                 "--save-recording", str(rec)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "basic_motion, episode 1 (seed 1)" in out and "random, episode 1" in out
    doc = read_recording(rec)
    assert [e["title"]["policy"] for e in doc["episodes"]] == ["basic_motion", "random"]
    again = tmp_path / "again.html"
    opened: list[str] = []
    monkeypatch.setattr("webbrowser.open", lambda uri: opened.append(uri) or True)
    assert main(["--from-recording", str(rec), "--html", str(again), "--open"]) == 0
    assert again.read_text() == page.read_text()  # the page is a function of the recording
    assert opened == [again.resolve().as_uri()]
    with pytest.raises(SystemExit) as done:  # an existing page is kept
        main([*base, "--html", str(page)])
    assert done.value.code == 2 and "--overwrite" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--compare", "basic_motion", "random"])  # --compare needs --html
    assert "go with --html" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--html", str(tmp_path / "x.html"), "--compare", "basic_motion", "nope"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.html", "r.html", "r.json"]


def test_a_row_of_a_run_or_of_the_shipped_records_plays_again(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``--from-episodes``: a wisar-eval run folder's row plays again on the run's env (its
    evaluation.json) and ends as recorded; a shipped row too (docs/data, paper_example); on
    another env the replay disagrees with the record and says so."""
    from baselines.evaluate import main as eval_main

    run = tmp_path / "run"
    argv = ["--scenario", "tiny", "--set", "time_limit_s=600", "--speeds", "2", "--directions",
            "2", "--policy", "basic_motion", "--policy", "random", "--workers", "1",
            "--no-progress", "--no-plots", "--out", str(run)]  # fmt: skip
    assert eval_main(argv) == 0
    records = [json.loads(line) for line in (run / "episodes.jsonl").read_text().splitlines()]
    page = tmp_path / "row.html"
    assert main(["--html", str(page), "--from-episodes", str(run), "--row", "5",
                 "--save-recording", str(tmp_path / "row.json"), "--no-progress"]) == 0  # fmt: skip
    ep = read_recording(tmp_path / "row.json")["episodes"][0]
    rec = records[5]
    assert ep["title"]["policy"] == rec["policy"] and ep["title"]["seed"] == rec["seed"]
    assert ep["outcome"]["found"] == rec["found"] and ep["outcome"]["steps"] == rec["steps"]
    with pytest.raises(SystemExit):  # the same row on the paper's env is another episode
        main(["--html", str(tmp_path / "x.html"), "--from-episodes", str(run), "--row", "5",
              "--scenario", "paper_example", "--no-progress"])  # fmt: skip
    assert "its record says" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--html", str(tmp_path / "x.html"), "--from-episodes", str(run), "--row", "99"])
    assert "--row must be in [0, 7]" in capsys.readouterr().err
    shipped = Path(__file__).resolve().parents[1] / "docs" / "data" / "policies.jsonl.gz"
    assert main(["--html", str(tmp_path / "s.html"), "--from-episodes", str(shipped),
                 "--no-progress"]) == 0  # fmt: skip
    assert "basic_motion, episode 0 (seed 0): found at t = 4788 s" in capsys.readouterr().out
