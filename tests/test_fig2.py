"""``hjb-drake benchmark fig2``, reduced (short runs, no calibration grid):
the page and the figure are written and say what they should."""

import re

import numpy as np

from hjb_drake.benchmark.drivers import DRIVERS
from hjb_drake.benchmark.drivers.fig2 import EXPERIMENTS, METHODS, _closest
from hjb_drake.cli import main


class _Result:
    def __init__(self, final):
        self.final_rms_error = final


def test_calibration_picks_the_closest_convergence_time():
    candidates = [
        (0.1, 4.0, 1.0, _Result(1e-4)),
        (0.2, 1.7, 2.0, _Result(1e-4)),
        (0.3, float("nan"), 3.0, _Result(1e-5)),
        (0.5, 0.9, 4.0, _Result(1e-4)),
    ]
    assert _closest(candidates, 1.5) == 1
    assert _closest(candidates, 0.8) == 3
    # None converging (or no reference): the smallest final error.
    assert _closest(candidates, float("nan")) == 2


def test_reduced_fig2_writes_the_page_and_the_figure(tmp_path, capsys):
    assert DRIVERS["fig2"] == "benchmarks/fig2.py"
    out_dir = tmp_path / "results"
    code = main(
        [
            "benchmark",
            "fig2",
            "--output-dir",
            str(out_dir),
            "--plant",
            "kinematic",
            "--duration",
            "0.4",
            "--no-calibration",
            "--no-dynamic-check",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0
    page = (out_dir / "fig2.md").read_text()
    figure = out_dir / "fig2.png"
    assert f"wrote {out_dir / 'fig2.md'}" in printed
    import matplotlib.image

    height, width = matplotlib.image.imread(figure).shape[:2]
    assert width > 1.5 * height > 0  # a row per experiment, six panels each
    assert "![Fig. 2](fig2.png)" in page
    assert "--duration 0.4" in page and "kinematic plant" in page
    for experiment in EXPERIMENTS:
        assert f"### ({experiment.panels}) {experiment.title}" in page
    # One table row per method and experiment, with its ANTC as printed.
    rows = [line for line in page.splitlines() if line.startswith("| Case")]
    table = [row for row in rows if "`!" in row]
    assert len(table) == len(EXPERIMENTS) * len(METHODS)
    for _, label, tag in METHODS:
        assert sum(f"{label} (`{tag}`)" in row for row in table) == len(EXPERIMENTS)
    for line in printed.splitlines():
        match = re.match(r"(\w+) (.+): converged .* ANTC ([0-9.e+-]+)", line)
        if match:
            assert any(
                f"| {match.group(3)} |" in row and match.group(2) in row
                for row in table
            ), line
    antcs = [float(row.split("|")[6]) for row in table]
    assert all(np.isfinite(antcs)) and min(antcs) > 0
    # 0.4 s is shorter than the 3 s the tracking error waits for: said so.
    assert "Ellipse, maximum position error after 3 s: paper's law – mm" in page
    # Every panel of the paper's fifteen named beside what is drawn there.
    for letter in "abcdefghijklmno":
        assert f"({letter})" in page, letter
    assert "| (d′), (i′), (n′) | (not in the paper) |" in page
    assert "## On the dynamic plant" not in page  # (--no-dynamic-check)
    # The paper's unreachable obstacle-case target is named as a deviation.
    assert "[0, 0.1, 0.4] m" in page and "out of the UR10's reach" in page
