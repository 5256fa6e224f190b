"""Named gain presets of the HJB controller: diag(Q) and diag(R) as 6-vectors.

- ``paper``: the paper's gains for Case I without obstacles and Case II
  (Q = 1e6 on position, 1e5 on orientation; R = 0.5, 1). They are continuous-
  time figures: the loop gain is about σ(J)·sqrt(Q/R) ≈ 1e3 1/s, and a
  sampled loop at 125 Hz is stable only while gain × period stays well below
  2. At 125 Hz they chatter between the velocity limits (see docs/controllers/hjb.md).
- ``paper_obstacle``: the paper's gains for Case I with obstacles (R halved).
- ``default``: the paper's Q scaled by 1e-4, R as in the paper: the same
  weighting between position and orientation, a loop gain about 100 times
  smaller, converging cleanly at 125 Hz in every scenario and plant mode.
"""

from __future__ import annotations

import numpy as np

GAIN_PRESETS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "default": ((100.0,) * 3 + (10.0,) * 3, (0.5,) * 3 + (1.0,) * 3),
    "paper": ((1e6,) * 3 + (1e5,) * 3, (0.5,) * 3 + (1.0,) * 3),
    "paper_obstacle": ((1e6,) * 3 + (1e5,) * 3, (0.25,) * 3 + (0.5,) * 3),
}


def resolve_gains(
    preset: str, q_diag=None, r_diag=None
) -> tuple[np.ndarray, np.ndarray]:
    """Returns (diag Q, diag R): the preset's, each overridden when given."""
    try:
        Q, R = GAIN_PRESETS[preset]
    except KeyError:
        raise ValueError(
            f"unknown gain preset {preset!r} (known: {', '.join(GAIN_PRESETS)})"
        ) from None
    Q = np.asarray(q_diag if q_diag is not None else Q, dtype=float)
    R = np.asarray(r_diag if r_diag is not None else R, dtype=float)
    return Q, R
