"""Runs an obstacle scenario with the three closed-form laws: the paper's,
hjb_avoid and hjb_reach.

    python examples/run_avoidance.py                       # regulation_obstacle_clear_goal
    python examples/run_avoidance.py --scenario regulation_obstacle

Writes ``<output-dir>/<name>_avoidance.html`` (the hjb_reach run as an
offline Meshcat replay, with the other laws' end-effector paths drawn: the
paper's in red, hjb_avoid's in orange) and ``<name>_avoidance.png`` (every
path, clearance and error), and prints every summary.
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
from hjb_drake.control.configs import (
    HjbAvoidConfig,
    HjbConfig,
    HjbLawConfig,
    HjbReachConfig,
)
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


# The laws compared, by label, and the colour of their path in the replay
# (the replay is hjb_reach's own).
LAWS = {"paper": HjbConfig, "hjb_avoid": HjbAvoidConfig, "hjb_reach": HjbReachConfig}
PATH_COLOURS = {
    "paper": Rgba(0.85, 0.1, 0.1, 1.0),
    "hjb_avoid": Rgba(0.95, 0.55, 0.1, 1.0),
}
REPLAYED = "hjb_reach"


def closed_form_laws(controller) -> dict:
    """The three closed-form laws with the scenario's shared HJB settings
    (gains, gain, guard); the scenario's own law keeps all of its fields."""
    if not isinstance(controller, HjbLawConfig):
        raise ScenarioError(
            f"controller: a !{type(controller).__name__}; this example compares "
            "the closed-form HJB laws"
        )
    shared = {
        f.name: getattr(controller, f.name) for f in dataclasses.fields(HjbLawConfig)
    }
    return {
        label: controller if type(controller) is config else config(**shared)
        for label, config in LAWS.items()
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
        for law, controller in closed_form_laws(scenario.controller).items():
            variant = copy.deepcopy(scenario)
            variant.controller = controller
            results[law] = run_scenario(
                variant, meshcat=meshcat if law == REPLAYED else None
            )
    except (ScenarioError, UnreachableTargetError, PreflightError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    paths = {label: end_effector_positions(result) for label, result in results.items()}
    draw_target(meshcat, results[REPLAYED].desired_pose[:, :3])
    draw_end_effector_path(meshcat, paths[REPLAYED])
    for law, colour in PATH_COLOURS.items():
        meshcat.SetLine(f"hjb/{law}_path", paths[law].T, 2.0, colour)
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
