"""The viewer page: its embedded data, and the page itself in headless Chromium."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from plotly.offline import get_plotlyjs

import swarmnav as sn
from swarmnav.results.result import SimulationResult
from swarmnav.viz import viewer

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TAB10 = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189)]


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    return sn.simulate(sn.load_scenario("paper").with_changes(duration=60.0))


def synthetic_result(n: int, frames: int, seed: int = 0) -> SimulationResult:
    """A large swarm without simulating: a drifting cloud with a random target tree."""
    rng = np.random.default_rng(seed)
    followers = tuple(sn.random_followers(n, seed=seed))
    times = np.linspace(0.0, 20.0, frames)
    leader = np.stack([0.5 * times, np.zeros(frames), 0.1 * times], axis=1)
    cloud = rng.normal(size=(n + 1, 3)) * 2.0 * n ** (1 / 3)
    cloud[0] = 0.0
    positions = leader[:, None, :] + cloud[None] + np.sin(times)[:, None, None]
    velocities = np.gradient(positions, times, axis=0)
    targets = np.array([-1] + [int(rng.integers(0, i)) for i in range(1, n + 1)])
    t_select = np.concatenate([[np.nan], np.sort(rng.uniform(0.0, 5.0, n))])
    distances = np.linalg.norm(positions - positions[:, np.maximum(targets, 0)], axis=2)
    distances[:, 0] = np.nan
    distances[times[:, None] < t_select[None, :]] = np.nan
    scenario = sn.load_scenario("paper").with_changes(
        followers=followers, positions=positions[0], duration=20.0, source=f"synthetic-{n}"
    )
    zeros = np.zeros(n + 1)
    return SimulationResult(
        scenario=scenario,
        times=times,
        positions=positions,
        velocities=velocities,
        distances=distances,
        theta=np.where(np.isnan(distances), np.nan, 1.0),
        accel_peak_ratio=rng.uniform(0.0, 0.5, (frames, n + 1)),
        targets=targets,
        t_select=t_select,
        max_distance_ratio=zeros,
        min_distance=zeros,
        max_speed_ratio=zeros,
        max_accel_ratio=zeros,
        violations=dict.fromkeys(("distance", "speed", "acceleration", "connectivity")),
    )


def _payload(page: str) -> dict:
    block = re.search(r'<script type="application/json" id="swarm-data">(.*?)</script>', page, re.S)
    assert block is not None
    return json.loads(block.group(1))


def _plotly_of(page: str) -> str:
    """The plotly.js the page carries (gzip, base64 in #plotly-js), unpacked."""
    import base64
    import gzip

    block = re.search(r'<script type="application/gzip;base64" id="plotly-js">(.*?)</script>', page)
    assert block is not None
    return gzip.decompress(base64.b64decode(block.group(1))).decode("utf-8")


def _u16(b64: str) -> np.ndarray:
    import base64

    return np.frombuffer(base64.b64decode(b64), dtype="<u2")


# --- the page and its data ---------------------------------------------------------------------


def test_page_is_self_contained(result, tmp_path):
    path = viewer.write_viewer(result, tmp_path / "viewer.html")
    assert sorted(tmp_path.iterdir()) == [path]  # written atomically, nothing left over
    page = path.read_text(encoding="utf-8")
    assert "<script src" not in page and "<link" not in page  # nothing fetched
    assert _plotly_of(page) == get_plotlyjs()  # plotly.js inlined, whole
    assert "__DATA__" not in page and "__VIEWER_JS__" not in page
    payload = _payload(page)
    assert payload["shown"] == list(range(result.scenario.n + 1))
    assert payload["frames"] == list(range(len(result.times)))


TODAY_PAPER_PAGE = 5_306_736
"""Bytes of the paper run's page before plotly.js was packed (measured at commit ef9ca8d)."""


def test_the_paper_page_is_at_most_half_the_old_size():
    page = viewer.viewer_html(sn.simulate(sn.load_scenario("paper")))
    assert len(page.encode("utf-8")) <= TODAY_PAPER_PAGE // 2


def test_opening_time_is_when_the_last_follower_selects(result):
    last = np.nanmax(result.t_select[1:])
    opening = viewer.opening_time(result)
    assert opening in result.times and last <= opening < last + 0.1 + 1e-9  # frames every 0.1 s
    payload = viewer.viewer_payload(result)
    assert payload["opening_time"] == opening
    assert payload["manoeuvres"] == [[20.0, "+z"], [50.0, "(-0.89, 0.45, 0)"]]
    nobody = SimulationResult(**{**vars(result), "t_select": np.full_like(result.t_select, np.nan)})
    assert viewer.opening_time(nobody) == result.times[-1]


def test_embedded_positions_and_ratios(result):
    payload = viewer.viewer_payload(result)
    pos = payload["positions"]
    q = _u16(pos["data"]).reshape(len(result.times), result.scenario.n + 1, 3)
    decoded = np.array(pos["lo"]) + q * np.array(pos["step"])
    step = np.array(pos["step"])
    assert np.all(np.abs(decoded - result.positions) <= step / 2 + 1e-12)
    assert step.max() < 1e-3  # sub-millimetre for the paper swarm
    distance = payload["ratios"]["distance"]
    q = _u16(distance["data"]).reshape(len(result.times), -1).astype(float)
    truth = result.distance_ratio
    np.testing.assert_array_equal(q == 65535, np.isnan(truth))
    finite = np.isfinite(truth)
    assert np.abs(q[finite] * distance["step"] - truth[finite]).max() <= distance["step"]


def test_targets_and_parameters(result):
    payload = viewer.viewer_payload(result)
    assert payload["target"] == result.targets.tolist()  # every agent shown: same numbering
    first = result.scenario.followers[0]
    assert payload["params"][1][0] == first.sensing_radius
    assert payload["params"][1][1:3] == [first.outer_radius, first.inner_radius]
    assert payload["params"][0] is None
    assert payload["metrics"]["components"][0] == 1


def test_palette_matches_the_figures(result):
    from matplotlib.colors import to_hex

    from swarmnav.viz.style import follower_colors

    scale = viewer.viewer_payload(result)["palette"]["colorscale"]
    n = result.scenario.n
    steps = [color for _, color in scale[::2]]
    assert steps == [to_hex(c) for c in follower_colors(n)]


def test_large_swarms_are_decimated():
    big = synthetic_result(6000, frames=40)
    payload = viewer.viewer_payload(big, max_agents=1000, max_agent_frames=12_000)
    shown = np.array(payload["shown"])
    assert shown[0] == 0 and len(shown) < big.scenario.n + 1
    assert len(shown) <= 1.5 * 1000
    # every shown follower's target is shown too, so its link can be drawn
    targets = np.array(payload["target"])
    assert np.all(targets[1:] >= 0)
    assert len(shown) * len(payload["frames"]) <= 12_000 + len(shown)  # + the last frame
    assert payload["frames"][-1] == len(big.times) - 1
    assert payload["metrics"] is None or len(payload["metrics"]["components"]) == len(
        payload["frames"]
    )
    assert "decimated" in payload["note"]


def test_shown_frames_keep_the_last():
    frames = viewer.shown_frames(101, 10, 200)
    assert frames[0] == 0 and frames[-1] == 100
    assert np.all(np.diff(frames) > 0)


# --- in a real browser -------------------------------------------------------------------------


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None and Path("/usr/bin/chromium").exists():
        found = "/usr/bin/chromium"
    if found is None:
        pytest.skip(
            "browser test skipped: Chromium not found (install Debian's `chromium` package; "
            "`make test` does so when run as root)"
        )
    return found


@pytest.fixture(scope="module")
def browser():
    executable = _chromium()
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="browser test skipped: playwright not installed"
    )
    with sync_api.sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


def _open(browser, path: Path):
    """A page on ``path`` that refuses every network request; returns (page, problems)."""
    page = browser.new_page(viewport={"width": 1100, "height": 760})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))

    def refuse(route):
        problems.append(f"network request: {route.request.url}")
        route.abort()

    page.route(re.compile(r"^(https?|wss?)://"), refuse)
    page.goto(path.resolve().as_uri())
    page.wait_for_selector("body[data-ready='1']", state="attached", timeout=90_000)
    return page, problems


def _redrawn(page, problems: list[str], action) -> None:
    """Run ``action`` and wait until the page has drawn again (fail with the page's errors)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    before = int(page.evaluate("document.body.dataset.draws"))
    action()
    try:
        page.wait_for_function(f"Number(document.body.dataset.draws) > {before}", timeout=20_000)
    except PlaywrightTimeout:
        pytest.fail(f"the page did not redraw; its errors: {problems}")
    page.wait_for_timeout(150)  # let the WebGL frame reach the screen


def _pixels(page) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    png = page.locator("#plot").screenshot()
    return np.asarray(Image.open(BytesIO(png)).convert("RGB")).astype(int)


def _has_colour(image: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 40) -> bool:
    return bool((np.abs(image - np.array(rgb)).sum(axis=2) < tolerance).sum() >= 3)


def test_viewer_in_chromium(browser, result, tmp_path):
    path = viewer.write_viewer(result, tmp_path / "viewer.html")
    page, problems = _open(browser, path)
    # colour by follower number, no legend, trails or links: coloured pixels are agents only
    page.evaluate("window.swarmViewer.layout.showlegend = false")
    _redrawn(page, problems, lambda: page.select_option("#indicator", "number"))
    _redrawn(page, problems, lambda: page.select_option("#trail", "0"))
    _redrawn(page, problems, lambda: page.uncheck("#links"))
    start = _pixels(page)
    assert (start.sum(axis=2) < 720).mean() > 0.01  # not blank
    assert sum(_has_colour(start, c) for c in TAB10) >= 4  # followers in the figures' colours
    assert _has_colour(start, (0, 0, 0), tolerance=60)  # the leader

    _redrawn(page, problems, lambda: page.locator("#time").fill("45"))
    later = _pixels(page)
    assert page.evaluate("window.swarmViewer.state.t") == pytest.approx(45.0)
    changed = (np.abs(later - start).sum(axis=2) > 60).mean()
    assert changed > 0.002  # the swarm moved on the screen
    assert sum(_has_colour(later, c) for c in TAB10) >= 4

    hover = page.evaluate(
        "(() => { const t = document.getElementById('plot')._fullData[0];"
        " return [t.hovertemplate, t.text[2], t.customdata[2]]; })()"
    )
    assert "r/\u03c1" in hover[0] and "|du/dt|/A" in hover[0]
    assert hover[1].startswith("<b>follower 3</b>")  # number and parameters
    assert hover[2][0] != "" and len(hover[2]) == 5  # target, r, and the three indicators

    _redrawn(page, problems, lambda: page.evaluate("window.swarmViewer.select(3)"))
    assert "follower" in page.locator("#info").inner_text()
    visible = page.evaluate("document.getElementById('plot')._fullData.map(t => t.visible)")
    assert visible[-3:] == [True, True, True]  # the spheres rho, rho', rho'' of follower 3

    page.evaluate("window.swarmViewer.setTime(0)")
    page.click("#play")
    page.wait_for_function("window.swarmViewer.state.t > 1", timeout=60_000)
    page.click("#play")
    assert page.locator("#play").inner_text() == "Play"
    assert problems == []
    page.close()


def test_decimated_swarm_in_chromium(browser, tmp_path):
    big = synthetic_result(10_000, frames=30)
    path = viewer.write_viewer(big, tmp_path / "viewer.html")
    page, problems = _open(browser, path)
    shown = page.evaluate("document.getElementById('plot')._fullData[0].x.length")
    assert 100 < shown < 10_000
    _redrawn(page, problems, lambda: page.locator("#time").fill("15"))
    assert (_pixels(page).sum(axis=2) < 720).mean() > 0.01
    assert problems == []
    page.close()


def test_viewer_tells_the_story_in_chromium(browser, result, tmp_path):
    path = viewer.write_viewer(result, tmp_path / "viewer.html")
    page, problems = _open(browser, path)
    state = "window.swarmViewer.state"
    assert page.evaluate(f"{state}.t") == pytest.approx(viewer.opening_time(result))
    assert page.evaluate("window.swarmViewer.series.time") == pytest.approx(
        viewer.opening_time(result)
    )
    ticks = page.evaluate("[...document.querySelectorAll('#manoeuvres option')].map(o => o.value)")
    assert [float(t) for t in ticks] == [20.0, 50.0]
    data = "document.getElementById('plot')._fullData"
    labels = page.evaluate(f"{data}.find(t => t.name === 'follower numbers')")
    assert labels["mode"] == "text" and labels["text"][:3] == ["1", "2", "3"]

    _redrawn(page, problems, lambda: page.locator("#time").fill("45"))
    assert page.evaluate("location.hash") == "#t=45.00"
    page.wait_for_function("window.swarmViewer.series.time === 45", timeout=10_000)

    _redrawn(page, problems, lambda: page.evaluate("window.swarmViewer.select(3)"))
    visible = page.evaluate(f"{data}.map(t => t.visible)")
    assert visible[-4:] == [True, True, True, True]  # rho, rho', rho'', rho''' of follower 3
    names = page.evaluate("document.getElementById('series').data.map(t => t.name)")
    assert names[:3] == [
        "r/\u03c1 (follower 3)",
        "|u|/U<sub>L</sub> (follower 3)",
        "|du/dt|/A (follower 3)",
    ]
    assert names[3:] == ["min distance [m]", "components"]
    series = page.evaluate("document.getElementById('series').data[0].y")
    expected = result.distance_ratio[:, 3]
    got = np.array([np.nan if v is None else v for v in series])
    np.testing.assert_allclose(got, expected, atol=2e-4, equal_nan=True)  # 16-bit quantised
    legend = page.locator("#legend").inner_text()
    assert "beyond the bound" in legend and "no target yet" in legend
    page.close()

    shared = browser.new_page()
    shared.goto(path.resolve().as_uri() + "#t=12.5")
    shared.wait_for_selector("body[data-ready='1']", state="attached", timeout=90_000)
    assert shared.evaluate(f"{state}.t") == 12.5  # a shared moment opens where it was
    shared.close()
    assert problems == []
