"""The paper's comparison controllers (and Drake's differential IK), with
the HJB controller's ports, selected by their config type.

Each module `hjb_drake.control.baselines.<name>` has ``make_controller(config,
kinematics, obstacles, spheres)``; its config dataclass is in
``hjb_drake.control.baselines.configs`` so scenarios can name it
(``controller: !SvfClikConfig {gain: 2.0}``), and
`hjb_drake.control.registry` builds it from that config.
"""

from __future__ import annotations

from hjb_drake.control.baselines.configs import (
    AdpConfig,
    DrakeDiffIkCollisionConfig,
    DrakeDiffIkConfig,
    RnnConfig,
    RrtKdlConfig,
    StompConfig,
    SvfClikConfig,
)

# Method name -> its config type, in Table I's order, then Drake's DiffIK.
BASELINE_CONFIGS = {
    "rrt_kdl": RrtKdlConfig,
    "svf_clik": SvfClikConfig,
    "stomp": StompConfig,
    "rnn": RnnConfig,
    "adp": AdpConfig,
    "drake_diffik": DrakeDiffIkConfig,
    "drake_diffik_collision": DrakeDiffIkCollisionConfig,
}


def baseline_name(config) -> str:
    """Returns the method name of a baseline config."""
    for name, config_type in BASELINE_CONFIGS.items():
        if isinstance(config, config_type):
            return name
    raise TypeError(f"not a baseline config: {type(config).__name__}")
