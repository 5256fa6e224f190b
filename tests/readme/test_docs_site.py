"""The documentation site builds strict, loads nothing from the network,
and renders in a real, headless Chromium (marker ``readme``; CI runs it with
the ``docs`` extra installed). Skipped, saying why, without MkDocs (the
``docs`` extra) or without Chromium (Debian: ``apt-get install chromium``);
the Chromium launch is the replay test's (``tests/test_replay_browser.py``).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from docs_blocks import README, REPO
from test_replay_browser import CHROMIUM, _screenshot

pytestmark = pytest.mark.readme

try:
    import mkdocs  # noqa: F401

    MKDOCS = True
except ImportError:
    MKDOCS = False

# A resource the browser loads by itself: a script, a stylesheet, an image,
# a frame, a font or an import in CSS. (A link a reader follows is no fetch.)
_FETCHED_HTML = re.compile(
    r"<(?:script|img|iframe|source|embed)\b[^>]*\bsrc=[\"']([^\"']+)"
    r"|<link\b[^>]*\bhref=[\"']([^\"']+)",
    re.IGNORECASE,
)
_FETCHED_CSS = re.compile(r"url\(\s*[\"']?([^\"')]+)|@import\s+[\"']([^\"']+)")


def _remote(url: str) -> bool:
    return url.startswith(("http://", "https://", "//"))


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    if not MKDOCS:
        pytest.skip('no MkDocs: pip install -e ".[docs]"')
    directory = tmp_path_factory.mktemp("site")
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "mkdocs",
            "build",
            "--strict",
            "--site-dir",
            str(directory),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    return directory


def test_every_page_is_built(site):
    for page in (
        "index",
        "getting-started",
        "scenarios",
        "controllers/hjb_reach",
        "results/table1",
        "performance",
        "api",
        "changelog",
    ):
        assert (site / f"{page}.html").is_file(), f"{page}.html not built"
    api = (site / "api.html").read_text()
    # The API page holds the docstrings, not just the directives.
    assert "run_scenario" in api and "Raises" in api and ":::" not in api
    # The home page's picture is in the site.
    index = (site / "index.html").read_text()
    images = re.findall(r"<img[^>]*src=\"([^\"]+)\"", index)
    assert images and all((site / src).is_file() for src in images), images
    changelog = (site / "changelog.html").read_text()
    assert "--8&lt;--" not in changelog and "Unreleased" in changelog


def test_no_page_fetches_from_the_network(site):
    remote = []
    for path in sorted(site.rglob("*")):
        if path.suffix == ".html":
            found = [a or b for a, b in _FETCHED_HTML.findall(path.read_text())]
        elif path.suffix == ".css":
            found = [a or b for a, b in _FETCHED_CSS.findall(path.read_text())]
        else:
            continue
        remote += [f"{path.relative_to(site)}: {url}" for url in found if _remote(url)]
    assert not remote, f"resources fetched at view time: {remote[:10]}"


def _heading_slugs(page: Path) -> set[str]:
    """The anchors MkDocs (toc's default slugify) gives a page's headings."""
    slugs = set()
    fence = False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fence = not fence
        if not fence and (m := re.match(r"#+\s+(.*)", line)):
            text = re.sub(r"[`*]", "", m[1]).lower()
            text = re.sub(r"[^\w\s-]", "", text).strip()
            slugs.add(re.sub(r"[-\s]+", "-", text))
    return slugs


def test_the_readme_links_resolve():
    """MkDocs checks the pages' links; this checks the front page's (files
    and anchors), which it does not build."""
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", README.read_text()):
        if _remote(target):
            continue
        path, _, anchor = target.partition("#")
        file = REPO / path
        if not file.exists() or anchor and anchor not in _heading_slugs(file):
            broken.append(target)
    assert not broken, f"README links to what is not there: {broken}"


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium installed")
def test_the_home_page_renders_offline(site, tmp_path):
    # A loaded machine now and then screenshots before the first paint: a
    # blank shot is taken again, twice, each with a fresh profile.
    for attempt in range(3):
        image = _screenshot(
            site / "index.html",
            tmp_path / "home.png",
            tmp_path / f"profile{attempt}",
            2000,
        )
        not_white = np.mean(np.any(image < 0.9, axis=-1))
        if not_white > 0.05:
            break
    # Not blank: text, tables and the plot are drawn...
    assert not_white > 0.05, f"the page is nearly blank ({not_white:.1%} drawn)"
    # ...with the theme's own stylesheet, loaded from disk: its navigation
    # bar across the top is blue (unstyled, the page starts white).
    bar = image[5:40].reshape(-1, 3).mean(axis=0)
    assert bar[2] > 0.7 and bar[0] < 0.4, f"no styled navigation bar: {bar}"
