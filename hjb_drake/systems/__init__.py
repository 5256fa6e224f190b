"""Drake LeafSystems of hjb_drake: the controller, target sources, the
collision-cost observer and the ideal velocity integrator."""

from hjb_drake.systems.controller import HjbController
from hjb_drake.systems.integrator import JointVelocityIntegrator
from hjb_drake.systems.observer import CollisionCostObserver
from hjb_drake.systems.targets import CircularTrajectorySource, FixedPoseSource

__all__ = [
    "CircularTrajectorySource",
    "CollisionCostObserver",
    "FixedPoseSource",
    "HjbController",
    "JointVelocityIntegrator",
]
