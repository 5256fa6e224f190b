"""Public path of running an episode (it lives in `hjb_drake.apps.episode.run`)."""

from hjb_drake.apps.episode.run import EpisodeResult, run_scenario

__all__ = ["EpisodeResult", "run_scenario"]
