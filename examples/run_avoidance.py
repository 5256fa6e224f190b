"""Runs an obstacle scenario with the paper's law and with hjb_avoid.

    python examples/run_avoidance.py                       # regulation_obstacle_clear_goal
    python examples/run_avoidance.py --scenario regulation_obstacle

Writes ``<output-dir>/<name>_avoidance.html`` (the hjb_avoid run as an offline
Meshcat replay, with both end-effector paths drawn: the paper's law in red)
and ``<name>_avoidance.png`` (both paths, clearances and errors), and prints
both summaries.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import sys
from pathlib import Path

import numpy as np
from pydrake.geometry import Rgba

from hjb_drake.apps.episode.plots import end_effector_positions, plot_law_comparison
from hjb_drake.apps.episode.preflight import PreflightError
from hjb_drake.apps.episode.run import run_scenario
from hjb_drake.cli.common import make_meshcat, scenario_from_args
from hjb_drake.control.configs import HjbAvoidConfig, HjbConfig
from hjb_drake.loading import ScenarioError
from hjb_drake.model.ik import UnreachableTargetError
from hjb_drake.sim.configs import PLANT_MODES
from hjb_drake.sim.viz import (
    draw_end_effector_path,
    draw_target,
    frame_camera,
    write_html_replay,
)

DEFAULT_SCENARIO = "regulation_obstacle_clear_goal"


def both_laws(controller) -> dict:
    """The paper's law and hjb_avoid with the scenario's shared HJB settings
    (gains, gain, guard); an hjb_avoid entry keeps its own avoidance ones."""
    if not isinstance(controller, HjbConfig):
        raise ScenarioError(
            f"controller: a !{type(controller).__name__}; this example compares "
            "the two HJB laws"
        )
    shared = {
        f.name: getattr(controller, f.name) for f in dataclasses.fields(HjbConfig)
    }
    avoid = controller if isinstance(controller, HjbAvoidConfig) else None
    return {
        "paper": HjbConfig(**shared),
        "hjb_avoid": avoid or HjbAvoidConfig(**shared),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO, metavar="FILE[:NAME]")
    parser.add_argument("--plant", choices=PLANT_MODES, help="override the plant mode")
    parser.add_argument("--output-dir", type=Path, default=Path("outputs"))
    args = parser.parse_args(argv)
    try:
        scenario = scenario_from_args(args)
        if not scenario.obstacles:
            raise ScenarioError(f"{args.scenario}: has no obstacles to avoid")
        results = {}
        meshcat = make_meshcat()
        for law, controller in both_laws(scenario.controller).items():
            variant = copy.deepcopy(scenario)
            variant.controller = controller
            results[law] = run_scenario(
                variant, meshcat=meshcat if law == "hjb_avoid" else None
            )
    except (ScenarioError, UnreachableTargetError, PreflightError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    paths = {label: end_effector_positions(result) for label, result in results.items()}
    draw_target(meshcat, results["hjb_avoid"].desired_pose[:, :3])
    draw_end_effector_path(meshcat, paths["hjb_avoid"])
    meshcat.SetLine(
        "hjb/paper_law_path", paths["paper"].T, 2.0, Rgba(0.85, 0.1, 0.1, 1.0)
    )
    frame_camera(meshcat, np.vstack(list(paths.values())))
    output = args.output_dir
    html = write_html_replay(meshcat, output / f"{scenario.name}_avoidance.html")
    png = plot_law_comparison(results, output / f"{scenario.name}_avoidance.png")
    for law, result in results.items():
        after = result.clearance[result.times >= 0.3]
        print(f"--- law: {law}")
        print(result.summary())
        print(
            f"minimum clearance after 0.3 s (whole arm): {100 * np.min(after):.2f} cm"
        )
    print(f"wrote html: {html}")
    print(f"wrote png: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
