"""The example scripts and the episode plots, on short kinematic runs."""

import base64
import importlib.util
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hjb_drake.apps.episode.plots import end_effector_positions, plot_episode
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.apps.episode.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _import_example(name: str):
    spec = importlib.util.spec_from_file_location(
        f"example_{name}", EXAMPLES / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _LinkCollector(HTMLParser):
    """Collects the URL attributes of the page's tags (not the script text)."""

    def __init__(self):
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if key in ("src", "href", "data") and value:
                self.urls.append((tag, key, value))


def _embedded_payloads(html: str) -> list[bytes]:
    """Decodes the data: URLs Drake's StaticHtml fetches its scene from."""
    literals = [
        m[1] for m in re.findall(r'fetch\(\s*(["\'])(.*?)\1', html, flags=re.DOTALL)
    ]
    assert literals, "no fetch(...) of the embedded scene"
    external = [url[:60] for url in literals if not url.startswith("data:")]
    assert not external, f"the page fetches from outside itself: {external}"
    return [base64.b64decode(url.split(",", 1)[1]) for url in literals]


def _assert_offline_replay(path: Path) -> None:
    assert path.stat().st_size > 100_000
    html = path.read_text()
    # Nothing the browser loads on opening: no <script src>, <link href>,
    # <img src> pointing elsewhere. (The inlined three.js keeps a few URLs in
    # its code, e.g. WebXR controller profiles fetched only in VR; those are
    # script text, not attributes.)
    collector = _LinkCollector()
    collector.feed(html)
    remote = [u for u in collector.urls if re.match(r"\s*(https?:)?//", u[2])]
    assert not remote, f"remote resources: {remote}"
    assert not re.search(r"<script[^>]*\ssrc\s*=", html), "a <script src=...> tag"
    # The scene, the meshes, the recording and the drawings are embedded.
    payload = b"".join(_embedded_payloads(html))
    assert b"set_animation" in payload, "no recording in the replay"
    assert b"hjb/target" in payload
    assert b"hjb/target_frame" in payload
    assert b"hjb/end_effector_path" in payload
    assert b"http://" not in payload and b"https://" not in payload


def test_run_regulation_writes_replay_and_plot(tmp_path, capsys):
    example = _import_example("run_regulation")
    code = example.main(
        ["--plant", "kinematic", "--duration", "2.0", "--output-dir", str(tmp_path)]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "ANTC" in out
    assert "kinematic plant" in out
    html = tmp_path / "regulation.html"
    png = tmp_path / "regulation.png"
    assert str(html) in out and str(png) in out
    _assert_offline_replay(html)
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert png.stat().st_size > 20_000
    resolved = load_scenario(tmp_path / "regulation.scenario.yaml")
    assert resolved.plant.mode == "kinematic"
    assert resolved.duration == 2.0


def test_bad_scenario_name_exits_2(tmp_path, capsys):
    example = _import_example("run_regulation")
    code = example.main(
        [
            "--scenario",
            "scenarios.yaml:no_such_scenario",
            "--output-dir",
            str(tmp_path),
        ]
    )
    captured = capsys.readouterr()
    assert code == 2
    assert "scenarios.yaml" in captured.err
    assert "no_such_scenario" in captured.err
    assert "Traceback" not in captured.err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["regulation_obstacle", "tracking_circle"])
def test_plot_episode(tmp_path, scenarios_file, name):
    scenario = load_scenario(scenarios_file, name)
    scenario.plant.mode = "kinematic"
    scenario.duration = 0.5
    result = run_scenario(scenario)
    positions = end_effector_positions(result)
    assert positions.shape == (result.q.shape[0], 3)
    path = plot_episode(result, tmp_path / f"{name}.png")
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert path.stat().st_size > 20_000


def test_run_avoidance_compares_the_closed_form_laws(tmp_path, capsys):
    example = _import_example("run_avoidance")
    code = example.main(["--plant", "kinematic", "--output-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    for law in ("paper", "hjb_avoid", "hjb_reach"):
        assert f"--- law: {law}" in out
    _assert_offline_replay(tmp_path / "regulation_obstacle_clear_goal_avoidance.html")
    png = tmp_path / "regulation_obstacle_clear_goal_avoidance.png"
    assert png.read_bytes()[:8] == PNG_SIGNATURE
