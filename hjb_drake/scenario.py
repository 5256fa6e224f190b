"""Public path of the episode scenario (it lives in
`hjb_drake.apps.episode.scenario`)."""

from hjb_drake.apps.episode.scenario import (  # noqa: F401
    Scenario,
    ScenarioError,
    dump_scenario,
    load_scenario,
    load_scenario_text,
    validate_scenario,
)
