"""The methods of the comparison, by name: the HJB law and the baselines."""

from __future__ import annotations

from hjb_drake.benchmark.episodes import Method
from hjb_drake.control.baselines import BASELINE_CONFIGS
from hjb_drake.control.configs import HjbConfig, HjbReachConfig

# Table I's order, our law that reaches every reachable goal, then the peer
# a Drake user would reach for.
METHOD_NAMES = (
    "rrt_kdl",
    "svf_clik",
    "stomp",
    "rnn",
    "adp",
    "hjb",
    "hjb_reach",
    "drake_diffik",
)
# Every name make_method takes.
KNOWN_METHODS = (*METHOD_NAMES, *(n for n in BASELINE_CONFIGS if n not in METHOD_NAMES))


def make_method(name: str, **config_fields) -> Method:
    """Returns the method `name` with its default config (fields overridden
    by `config_fields`)."""
    if name == "hjb":
        return Method("hjb", HjbConfig(**config_fields))
    if name == "hjb_reach":
        return Method("hjb_reach", HjbReachConfig(**config_fields))
    if name not in BASELINE_CONFIGS:
        raise ValueError(f"unknown method {name!r} (known: {', '.join(KNOWN_METHODS)})")
    return Method(name, BASELINE_CONFIGS[name](**config_fields))
