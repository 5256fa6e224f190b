"""Public path of the episode scenario (it lives in
`hjb_drake.apps.episode.scenario`)."""

from hjb_drake.apps.episode.scenario import (
    Scenario,
    dump_scenario,
    load_scenario,
    load_scenario_text,
    validate_scenario,
)
from hjb_drake.loading import ScenarioError

__all__ = [
    "Scenario",
    "ScenarioError",
    "dump_scenario",
    "load_scenario",
    "load_scenario_text",
    "validate_scenario",
]
