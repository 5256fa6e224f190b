"""hjb-drake: the closed-form HJB joint-velocity controller of Prakash,
Mohanta and Behera for a UR10, as Drake systems.

Start at ``hjb_drake.apps.episode.scenario`` (a scenario is data), ``hjb_drake.apps.episode.diagram``
(one builder wires it) and ``hjb_drake.apps.episode.run.run_scenario``.
"""

__version__ = "0.1.0"
