"""Simulated eye-to-hand visual feedback (the paper's section VI): a camera
that measures an item's pose late, noisily and not always, and a
constant-velocity Kalman filter that turns its measurements into the target
pose and twist the tracking controller takes.

Wiring (conveyor case): ``ConveyorTargetSource.desired_pose`` (or
``item_pose``) → ``ItemCamera.true_pose``; the camera's three outputs → the
filter's inputs of the same names; the filter's ``desired_pose`` and
``desired_twist`` → the controller's, in place of the true source's.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hjb_drake.apps.warehouse.config import CameraConfig, EstimatorConfig
from hjb_drake.systems.callbacks import weak_method

_NO_TIME = -1.0
IDENTITY_POSE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
# A frame record: [capture time, valid, pose (7)].
_FRAME = 9


def _frame(time: float, valid: float, pose) -> np.ndarray:
    return np.concatenate([[time, valid], pose])


class DelayedFrameCamera(LeafSystem):
    """A camera fixed in the world whose frames become measurements late:
    what the pose-noise camera (``ItemCamera``) and the rendered one
    (``hjb_drake.apps.warehouse.rendered_camera.RenderedItemCamera``) share.

    Frames are captured at ``rate_hz`` (a periodic discrete update at
    t_k = offset + k / rate_hz). A subclass's ``measure`` makes frame k's
    measurement (valid or not, and the pose); a frame becomes available
    ``latency`` after its capture: the captured frames wait in a queue in
    the discrete state, and the outputs at time t show the newest valid
    frame captured at or before t − latency.

    Ports:
        measured_pose (7): the newest available valid measurement (the
            identity pose before the first).
        measurement_time (1): its capture time, s (-1 before the first).
        measurement_valid (1): 1 when the newest available frame was valid
            (0 while frames are being lost, or before the first).

    Args:
        rate_hz: the frame rate, Hz (> 0).
        latency: capture to availability, s (>= 0).
        offset: the first frame's capture time, s.
    """

    __slots__ = ()

    def __init__(self, rate_hz: float, latency: float, offset: float = 0.0):
        super().__init__()
        if rate_hz <= 0 or latency < 0:
            raise ValueError("camera rate_hz must be > 0 and latency >= 0")
        self._period = 1.0 / rate_hz
        self._latency = float(latency)
        self._offset = float(offset)
        # Frames captured in (t - latency, t] are still in flight.
        self._queue_length = math.floor(self._latency / self._period) + 2
        initial = np.tile(_frame(_NO_TIME, 0.0, IDENTITY_POSE), 1 + self._queue_length)
        # Slot 0: the newest frame already delivered at the last capture
        # (time and pose of the newest valid one, the valid flag of the
        # newest); slots 1..: frames in flight, oldest first.
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period,
            offset_sec=self._offset,
            update=weak_method(self._capture),
        )
        depends = {self.time_ticket(), self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "measured_pose", BasicVector(7), weak_method(self._calc_pose), depends
        )
        self.DeclareVectorOutputPort(
            "measurement_time", BasicVector(1), weak_method(self._calc_time), depends
        )
        self.DeclareVectorOutputPort(
            "measurement_valid", BasicVector(1), weak_method(self._calc_valid), depends
        )

    @property
    def period(self) -> float:
        return self._period

    def frame_index(self, t: float) -> int:
        """The index k of the frame captured at t."""
        return round((t - self._offset) / self._period)

    def measure(self, context, k: int, discrete_state) -> tuple[bool, np.ndarray]:
        """Frame k's measurement at the context's time: (valid, pose (7))."""
        raise NotImplementedError

    def _delivered(self, state: np.ndarray, t: float) -> np.ndarray:
        """Slot 0 updated with every in-flight frame available at time t."""
        frames = state.reshape(-1, _FRAME)
        held = frames[0].copy()
        for frame in frames[1:]:
            if frame[0] < 0 or frame[0] + self._latency > t + 1e-9:
                continue
            held[1] = frame[1]
            if frame[1] > 0:
                held[0] = frame[0]
                held[2:] = frame[2:]
        return held

    def _capture(self, context, discrete_state) -> None:
        t = context.get_time()
        state = context.get_discrete_state(self._state_index).get_value()
        frames = state.reshape(-1, _FRAME)
        held = self._delivered(state, t)
        pending = [
            f for f in frames[1:] if f[0] >= 0 and f[0] + self._latency > t + 1e-9
        ]
        valid, pose = self.measure(context, self.frame_index(t), discrete_state)
        pending.append(_frame(t, 1.0 if valid else 0.0, pose))
        empty = _frame(_NO_TIME, 0.0, IDENTITY_POSE)
        pending = pending[-self._queue_length :]
        pending += [empty] * (self._queue_length - len(pending))
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([held, *pending])
        )

    def _held(self, context) -> np.ndarray:
        state = context.get_discrete_state(self._state_index).get_value()
        return self._delivered(state, context.get_time())

    def _calc_pose(self, context, output) -> None:
        output.SetFromVector(self._held(context)[2:])

    def _calc_time(self, context, output) -> None:
        output.SetFromVector(self._held(context)[:1])

    def _calc_valid(self, context, output) -> None:
        output.SetFromVector(self._held(context)[1:2])


def frame_is_lost(
    t: float, blackouts, dropout_probability: float, rng: np.random.Generator
) -> bool:
    """A frame captured at t is lost in a blackout, or with the dropout
    probability (drawn from `rng`)."""
    if any(b.start <= t < b.end for b in blackouts):
        return True
    return bool(rng.random() < dropout_probability)


class ItemCamera(DelayedFrameCamera):
    """A camera fixed in the world that measures an item's pose from the
    true pose plus noise (the fast option: nothing is rendered).

    Frames are captured at ``rate_hz`` and delivered ``latency`` late
    (``DelayedFrameCamera``). A frame is lost with probability
    ``dropout_probability`` or when t_k falls in a blackout; otherwise it is
    the true pose with Gaussian noise of ``position_noise_std`` per axis on
    the position (the orientation is exact).

    The noise and the dropouts of frame k come from a numpy Generator seeded
    with (``random_seed``, k), so a run is the same for one seed whatever
    contexts or simulators evaluate it.

    .. pydrake_system::

        name: ItemCamera
        input_ports:
        - true_pose
        - visible (optional)
        output_ports:
        - measured_pose
        - measurement_time
        - measurement_valid

    Ports:
        true_pose (7): the item's pose [p ; q_wxyz] in W.
        visible (1): 0 while the item is out of the camera's view (not yet
            on the belt): its frames are lost; visible when unconnected.
        measured_pose, measurement_time, measurement_valid: as
            ``DelayedFrameCamera``'s.

    Args:
        config: rate, latency, noise, dropouts and seed.
    """

    __slots__ = ()

    def __init__(self, config: CameraConfig | None = None):
        config = config or CameraConfig()
        super().__init__(config.rate_hz, config.latency)
        if config.random_seed < 0:
            raise ValueError("camera random_seed must be >= 0")
        self._config = config
        self._true_pose_port = self.DeclareVectorInputPort("true_pose", 7)
        self._visible_port = self.DeclareVectorInputPort("visible", 1)

    def frame_is_lost(self, frame_index: int, rng: np.random.Generator) -> bool:
        return frame_is_lost(
            frame_index * self._period,
            self._config.blackouts,
            self._config.dropout_probability,
            rng,
        )

    def measure(self, context, k: int, discrete_state) -> tuple[bool, np.ndarray]:
        rng = np.random.default_rng([self._config.random_seed, k])
        lost = self.frame_is_lost(k, rng)
        if self._visible_port.HasValue(context):
            lost = lost or self._visible_port.Eval(context)[0] < 0.5
        pose = np.array(self._true_pose_port.Eval(context), dtype=float)
        pose[:3] += rng.normal(0.0, self._config.position_noise_std, 3)
        return not lost, pose


# Layout of the filter's state.
_T, _INIT, _TM, _P, _V, _Q, _COV = 0, 1, 2, slice(3, 6), slice(6, 9), slice(9, 13), 13
# When the newest measurement arrived (the update that used it).
_TR = _COV + 36


class ConstantVelocityKalmanFilter(LeafSystem):
    """Estimates a target's position and velocity from delayed camera
    measurements, with a constant-velocity model, at the control rate.

    Each update (period ``config.period``) predicts the state x = [p ; v]
    over the period with white-acceleration process noise, then, if the
    camera's ``measurement_time`` t_m is new, updates with its position z.
    The measurement is of the position at t_m, not now: with Δ = t − t_m,
    z = p(t_m) = p(t) − Δ v(t), so the update uses H = [I, −Δ I]
    (latency compensation), with the process noise over Δ added to the
    measurement noise. The first measurement initializes p, with v = 0;
    a measurement farther than ``reset_distance`` from the prediction (a new
    item) re-initializes p and keeps v. The orientation is the last
    measurement's; the angular velocity is zero.

    The outputs are the estimate extrapolated to the current time (so a
    controller updating at the same instant sees p(t), not p one period
    ago).

    .. pydrake_system::

        name: ConstantVelocityKalmanFilter
        input_ports:
        - measured_pose
        - measurement_time
        - measurement_valid
        output_ports:
        - desired_pose
        - desired_twist
        - covariance_trace
        - stale

    Ports:
        measured_pose (7): the camera's measurement [p ; q_wxyz].
        measurement_time (1): its capture time (negative: none yet).
        measurement_valid (1): the camera's flag (informational: a new
            measurement is recognized by its time).
        desired_pose (7): the estimated pose [p + v (t − t_update) ; q].
        desired_twist (6): the estimated twist [v ; 0].
        covariance_trace (1): trace of the 6×6 covariance of [p ; v]
            (m² + m²/s², a convergence indicator).
        stale (1): 1 before the first measurement and when no new one has
            arrived for more than ``stale_timeout`` (counted from its arrival,
            not its capture, so a latency longer than the timeout is not
            "stale").

    Args:
        config: period, noises, prior, timeout and reset distance.
    """

    __slots__ = ()

    def __init__(self, config: EstimatorConfig | None = None):
        super().__init__()
        self._config = config or EstimatorConfig()
        if self._config.period <= 0:
            raise ValueError("estimator period must be > 0")
        self._pose_port = self.DeclareVectorInputPort("measured_pose", 7)
        self._time_port = self.DeclareVectorInputPort("measurement_time", 1)
        self.DeclareVectorInputPort("measurement_valid", 1)
        initial = np.zeros(_TR + 1)
        initial[_TM] = _NO_TIME
        initial[_TR] = _NO_TIME
        initial[_Q] = [1.0, 0.0, 0.0, 0.0]
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._config.period,
            offset_sec=0.0,
            update=weak_method(self._update),
        )
        self.DeclareVectorOutputPort(
            "desired_pose",
            BasicVector(7),
            weak_method(self._calc_pose),
            {self.time_ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_twist",
            BasicVector(6),
            weak_method(self._calc_twist),
            {self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "covariance_trace",
            BasicVector(1),
            weak_method(self._calc_trace),
            {self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "stale",
            BasicVector(1),
            weak_method(self._calc_stale),
            {self.time_ticket(), self.xd_ticket()},
        )

    def _process_noise(self, dt: float) -> np.ndarray:
        q = self._config.acceleration_noise_std**2
        block = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        return np.kron(block, np.eye(3))

    @staticmethod
    def _transition(dt: float) -> np.ndarray:
        return np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(3))

    def _update(self, context, discrete_state) -> None:
        t = context.get_time()
        s = np.array(context.get_discrete_state(self._state_index).get_value())
        x = np.concatenate([s[_P], s[_V]])
        P = s[_COV:_TR].reshape(6, 6)
        if s[_INIT] > 0:
            dt = t - s[_T]
            F = self._transition(dt)
            x = F @ x
            P = F @ P @ F.T + self._process_noise(dt)
        t_m = float(self._time_port.Eval(context)[0])
        if t_m >= 0 and t_m > s[_TM] + 1e-9 and t_m <= t + 1e-9:
            z_pose = np.asarray(self._pose_port.Eval(context), dtype=float)
            x, P = self._correct(x, P, s[_INIT] > 0, z_pose[:3], t - t_m)
            s[_INIT] = 1.0
            s[_TM] = t_m
            s[_TR] = t
            s[_Q] = z_pose[3:]
        s[_T] = t
        s[_P], s[_V] = x[:3], x[3:]
        s[_COV:_TR] = P.reshape(-1)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(s)

    def _correct(self, x, P, initialized, z, delay):
        sigma2 = self._config.measurement_noise_std**2
        eye = np.eye(3)
        if not initialized:
            # Prior at t_m: p = z, v = 0; then carried over the delay.
            x = np.concatenate([z, np.zeros(3)])
            P = np.diag([sigma2] * 3 + [self._config.initial_velocity_std**2] * 3)
            F = self._transition(delay)
            return F @ x, F @ P @ F.T
        H = np.hstack([eye, -delay * eye])
        innovation = z - H @ x
        if np.linalg.norm(innovation) > self._config.reset_distance:
            x = x.copy()
            x[:3] = z + delay * x[3:]
            P = P.copy()
            P[:3, :] = 0.0
            P[:, :3] = 0.0
            P[:3, :3] = (sigma2 + delay**2 * P[3, 3]) * eye
            return x, P
        R = sigma2 * eye + self._process_noise(delay)[:3, :3]
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T
        x = x + K @ innovation
        I_KH = np.eye(6) - K @ H
        P = I_KH @ P @ I_KH.T + K @ R @ K.T
        return x, P

    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    def _calc_pose(self, context, output) -> None:
        s = self._state(context)
        p = s[_P] + s[_V] * (context.get_time() - s[_T])
        output.SetFromVector(np.concatenate([p, s[_Q]]))

    def _calc_twist(self, context, output) -> None:
        output.SetFromVector(np.concatenate([self._state(context)[_V], np.zeros(3)]))

    def _calc_trace(self, context, output) -> None:
        output.SetFromVector([np.trace(self._state(context)[_COV:_TR].reshape(6, 6))])

    def _calc_stale(self, context, output) -> None:
        s = self._state(context)
        since_arrival = context.get_time() - s[_TR]
        stale = s[_INIT] <= 0 or since_arrival > self._config.stale_timeout
        output.SetFromVector([1.0 if stale else 0.0])
