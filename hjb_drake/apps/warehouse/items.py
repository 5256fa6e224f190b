"""Where the items are on their source (the table or the belt), as pure
functions of time: what the item sources output and what the supervisor
draws for items still on their source."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hjb_drake.apps.warehouse.config import TableConfig
from hjb_drake.apps.warehouse.conveyor import Belt

# Where an item not (or no longer) on its source is drawn: out of sight.
HIDDEN_POSITION = np.array([0.0, 0.0, -10.0])


@dataclass(frozen=True)
class TableLayout:
    """The table's items: grasp points fixed in W."""

    positions: np.ndarray  # (N, 3)

    @classmethod
    def from_config(cls, config: TableConfig) -> TableLayout:
        positions = np.array([item.position for item in config.items], dtype=float)
        return cls(positions.reshape(-1, 3))

    @property
    def num_items(self) -> int:
        return len(self.positions)

    def source_positions(self, t: float) -> np.ndarray:
        """Every item's grasp point on the table (N, 3)."""
        return self.positions.copy()


def belt_source_positions(belt: Belt, num_items: int, t: float) -> np.ndarray:
    """Every item's grasp point on the belt at t (N, 3); items not yet on
    the belt or past its end at HIDDEN_POSITION."""
    positions = np.tile(HIDDEN_POSITION, (num_items, 1))
    for index in range(num_items):
        s = belt.arc_length(index, t)
        if 0.0 <= s <= belt.config.length:
            positions[index] = belt.grasp_point(index, s)
    return positions
