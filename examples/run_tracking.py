"""Runs a tracking scenario (the paper's Case II, a circle) and keeps its
results.

    python examples/run_tracking.py                   # the packaged tracking_circle
    python examples/run_tracking.py --plant kinematic --meshcat

Writes ``<output-dir>/<name>.html``, ``<name>.png`` and
``<name>.scenario.yaml`` and prints the summary and the steady-state position
error after 3 s.
"""

from __future__ import annotations

import sys

import numpy as np

from hjb_drake.apps.episode.run import EpisodeResult
from hjb_drake.cli.common import episode_argument_parser, run_episode_example

DEFAULT_SCENARIO = "tracking_circle"
STEADY_STATE_START = 3.0


def steady_state_error(result: EpisodeResult, start: float = STEADY_STATE_START) -> str:
    """Describes the position error norm from `start` on, in mm."""
    mask = result.times >= start
    if not np.any(mask):
        return (
            f"steady-state position error (t >= {start:g} s): n/a, the run is shorter"
        )
    norms = 1000.0 * np.linalg.norm(result.e[mask, :3], axis=1)
    return (
        f"steady-state position error (t >= {start:g} s): "
        f"max {norms.max():.3f} mm, mean {norms.mean():.3f} mm"
    )


def main(argv: list[str] | None = None) -> int:
    """Runs the example; returns the exit code."""
    parser = episode_argument_parser(__doc__.split("\n\n")[0], DEFAULT_SCENARIO)
    args = parser.parse_args(argv)
    return run_episode_example(args, report=lambda result: [steady_state_error(result)])


if __name__ == "__main__":
    sys.exit(main())
