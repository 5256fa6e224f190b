"""The yardstick of the simulation core's speed: the smallest pydrake diagram
of the same regulation loop, against which ``benchmarks/performance.py``
measures ours in the same run.

It is not product code: no guards, no diagnostics, no faults, no score. One
Python ``LeafSystem`` with one periodic discrete update at the control
period reads q, sets it on an arm-only plant context, asks Drake for the
flange pose and Jacobian, computes eq. (16) with numpy and saturates it; the
arm is Drake's C++ ``Integrator`` (kinematic, explicit Euler at the control
period) or a 1 ms discrete ``MultibodyPlant`` with PD actuators tracking
``Integrator`` + ``Multiplexer`` (dynamic); two loggers (command, state).
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, PdControllerGains
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Integrator, LogVectorOutput, Multiplexer

from hjb_drake.model.arm import add_ur10_model, make_kinematics_plant
from hjb_drake.sim.configs import PlantConfig


class MinimalHjbController(LeafSystem):
    """Eq. (16) at a fixed rate, and nothing else."""

    __slots__ = ()

    def __init__(
        self, plant: MultibodyPlant, X_WR: RigidTransform, Q, R, period, input_size
    ):
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._flange = plant.GetFrameByName("tool0")
        self._world = plant.world_frame()
        self._p_WR = X_WR.translation()
        self._R_RW = X_WR.rotation().inverse()
        self._Q = np.asarray(Q, dtype=float)
        self._R_inverse_sqrt = 1.0 / np.sqrt(np.asarray(R, dtype=float))
        self._limits = plant.GetVelocityUpperLimits()
        n = plant.num_positions()
        self._n = n
        # q alone (kinematic) or the plant's [q ; v] (dynamic).
        self._q_port = self.DeclareVectorInputPort("q", input_size)
        self._u_index = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("u", self._u_index)

    def _update(self, context, discrete_state) -> None:
        q = self._q_port.Eval(context)[: self._n]
        self._plant.SetPositions(self._plant_context, q)
        X_WE = self._plant.CalcRelativeTransform(
            self._plant_context, self._world, self._flange
        )
        J_spatial = self._plant.CalcJacobianSpatialVelocity(
            self._plant_context,
            JacobianWrtVariable.kV,
            self._flange,
            np.zeros(3),
            self._world,
            self._world,
        )
        rotation = (X_WE.rotation() @ self._R_RW).ToAngleAxis()
        e = np.concatenate(
            [X_WE.translation() - self._p_WR, rotation.axis() * rotation.angle()]
        )
        J = np.vstack([J_spatial[3:], J_spatial[:3]])
        gradient = J.T @ e
        norm = np.linalg.norm(gradient)
        u = np.zeros(self._n)
        if norm > 1e-9:
            u = -self._R_inverse_sqrt * gradient / norm * np.sqrt(e @ (self._Q * e))
        ratio = np.max(np.abs(u) / self._limits)
        if ratio > 1.0:
            u /= ratio
        discrete_state.set_value(self._u_index, u)


def build_minimal_loop(
    mode: str, X_WR: RigidTransform, Q, R, period: float, plant_time_step=0.001
):
    """The minimal diagram in plant `mode`; returns (diagram, set_start):
    ``set_start(context, q0)`` puts the arm at q0, at rest."""
    builder = DiagramBuilder()
    arm_plant = make_kinematics_plant()
    n = arm_plant.num_positions()
    controller = builder.AddSystem(
        MinimalHjbController(
            arm_plant, X_WR, Q, R, period, n if mode == "kinematic" else 2 * n
        )
    )
    arm = builder.AddSystem(Integrator(n))
    builder.Connect(controller.get_output_port(), arm.get_input_port())
    if mode == "kinematic":
        builder.Connect(arm.get_output_port(), controller.get_input_port())
        LogVectorOutput(controller.get_output_port(), builder, period)
        LogVectorOutput(arm.get_output_port(), builder, period)
        diagram = builder.Build()

        def set_start(context, q0):
            arm.set_integral_value(arm.GetMyMutableContextFromRoot(context), q0)

        return diagram, set_start
    config = PlantConfig().multibody_plant
    config.time_step = plant_time_step
    plant, _ = AddMultibodyPlant(config, builder)
    instance = add_ur10_model(plant)
    driver = PlantConfig().driver
    for index, kp, kd in zip(
        plant.GetJointActuatorIndices(), driver.kp, driver.kd, strict=True
    ):
        plant.get_mutable_joint_actuator(index).set_controller_gains(
            PdControllerGains(p=kp, d=kd)
        )
    plant.Finalize()
    desired = builder.AddSystem(Multiplexer([n, n]))
    builder.Connect(arm.get_output_port(), desired.get_input_port(0))
    builder.Connect(controller.get_output_port(), desired.get_input_port(1))
    builder.Connect(
        desired.get_output_port(), plant.get_desired_state_input_port(instance)
    )
    gravity = builder.AddSystem(
        InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation)
    )
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port(0))
    builder.Connect(gravity.get_output_port(0), plant.get_actuation_input_port())
    builder.Connect(plant.get_state_output_port(), controller.get_input_port())
    LogVectorOutput(controller.get_output_port(), builder, period)
    LogVectorOutput(plant.get_state_output_port(), builder, period)
    diagram = builder.Build()

    def set_start(context, q0):
        arm.set_integral_value(arm.GetMyMutableContextFromRoot(context), q0)
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q0)

    return diagram, set_start


def run_minimal_loop(
    mode: str, q0, X_WR: RigidTransform, Q, R, period: float, duration: float
) -> float:
    """Builds and runs the minimal loop for `duration` s from q0; returns
    the wall seconds of the whole build and run."""
    start = time.perf_counter()
    diagram, set_start = build_minimal_loop(mode, X_WR, Q, R, period)
    simulator = Simulator(diagram)
    ResetIntegratorFromFlags(simulator, "explicit_euler", period)
    context = simulator.get_mutable_context()
    set_start(context, np.asarray(q0, dtype=float))
    simulator.Initialize()
    simulator.AdvanceTo(duration + 0.5 * period)
    return time.perf_counter() - start
