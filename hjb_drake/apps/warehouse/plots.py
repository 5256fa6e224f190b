"""Static plots of a warehouse run, with matplotlib's Figure (no pyplot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hjb_drake.apps.warehouse.pick_place import PHASES
from hjb_drake.apps.warehouse.run import WarehouseResult
from hjb_drake.output_files import write_atomically


def plot_warehouse(result: WarehouseResult, path) -> Path:
    """Writes a PNG of a warehouse run.

    Panels: (a) the position tracking error ‖e_p‖ during each item's
    approach and descent, against the time since its approach began (log
    scale; the grasp tolerance dashed); (b) the supervisor's phase over time,
    with each item's outcome; (c) the arm's clearance to the scene; (d) the
    perception error ‖p̂ − p‖ of the camera's filtered item position.
    """
    figure = Figure(figsize=(13.0, 8.5), layout="constrained")
    axes = figure.subplots(2, 2)
    ax = axes[0, 0]
    for index, elapsed, error in result.approach_errors():
        ax.semilogy(elapsed, np.maximum(1000.0 * error, 1e-3), label=f"item {index}")
    tolerance = 1000.0 * result.scenario.supervisor.position_tolerance
    ax.axhline(
        tolerance, color="k", linestyle="--", linewidth=1, label="grasp tolerance"
    )
    ax.set_xlabel("time since the approach began (s)")
    ax.set_ylabel("‖e_p‖ (mm)")
    ax.set_title("(a) tracking error during each approach and descent")
    ax.legend(fontsize=7, ncol=2)

    ax = axes[0, 1]
    ax.step(result.times, result.phase, where="post", linewidth=1)
    ax.set_yticks(range(len(PHASES)), PHASES)
    for record in result.records:
        marker = "o" if record.outcome == "placed" else "x"
        ax.plot(record.ended, PHASES.index("done"), marker, color="C3")
        ax.annotate(
            str(record.index),
            (record.ended, PHASES.index("done") - 0.4),
            fontsize=7,
            ha="center",
        )
    ax.set_xlabel("time (s)")
    ax.set_title("(b) supervisor phase; o placed, x skipped (item index)")

    ax = axes[1, 0]
    ax.plot(result.times, 100.0 * result.clearance, linewidth=1)
    ax.axhline(0.0, color="k", linewidth=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("clearance (cm)")
    ax.set_title("(c) arm's clearance to the scene (capped at the query's cut-off)")

    ax = axes[1, 1]
    if result.estimated_item_position is not None:
        times, error = result.estimate_errors()
        ax.semilogy(times, np.maximum(1000.0 * error, 1e-3), ".", markersize=1)
        ax.set_ylabel("‖p̂ − p‖ (mm)")
        ax.set_title("(d) camera + filter error on the item in view (when fresh)")
    else:
        ax.text(0.5, 0.5, "no camera (true item poses)", ha="center", va="center")
        ax.set_title("(d) perception")
    ax.set_xlabel("time (s)")
    figure.suptitle(result.summary().splitlines()[0], fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda temporary: figure.savefig(temporary, dpi=110))
    return path
