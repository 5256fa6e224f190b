"""Closed-form inverse kinematics of a UR-type arm: every joint solution of a
pose, its IK branch, and the solution nearest a given configuration.

A UR arm (UR3/5/10/16 and their e-Series) has the standard
Denavit-Hartenberg structure with zero joint offsets,

    A1 = Rz(q1) Tz(d1) Rx(+π/2)     A4 = Rz(q4) Tz(d4) Rx(+π/2)
    A2 = Rz(q2) Tx(a2)              A5 = Rz(q5) Tz(d5) Rx(−π/2)
    A3 = Rz(q3) Tx(a3)              A6 = Rz(q6) Tz(d6)

(Universal Robots' published parameters; the UR10's are d1 = 0.1273,
a2 = −0.612, a3 = −0.5723, d4 = 0.163941, d5 = 0.1157, d6 = 0.0922, m).
Joints 2-4 are parallel, so a pose has up to eight solutions, two per
choice of the three *branches*:

    shoulder  which side of the base the wrist centre is reached from
              (q1 = φ + asin(d4/r) or φ + π − asin(d4/r));
    elbow     sign of sin q3 (the elbow's bend; q3 = 0 is the stretched arm);
    wrist     sign of sin q5 (q5 = 0 is the wrist singularity).

The solution is closed form (a handful of atan2/acos, no iteration), so a
controller can call it at every tick. ``UrArmIk.from_kinematics`` reads the
parameters off the arm's plant and checks them against Drake's forward
kinematics, so a model that is not of this structure is refused, not
silently mis-solved. Pure numpy; the plant is only read at construction.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hjb_drake.model.kinematics import ArmKinematics

_TWO_PI = 2.0 * math.pi
# FK of the parameters read off a plant must match Drake's to this, m / rad.
_MODEL_CHECK_TOLERANCE = 1e-9
# An argument of asin/acos beyond ±1 by less than this is rounding (the pose
# is on the boundary of reach); beyond it, the branch has no solution.
_REACH_ROUNDING = 1e-9
# |sin q5| below this is the wrist singularity: q4 and q6 are then not
# determined separately, and q6 is taken from the reference configuration.
_WRIST_SINGULAR = 1e-9


class Branch(NamedTuple):
    """An IK branch: each field is +1 or −1 (see the module docstring)."""

    shoulder: int
    elbow: int
    wrist: int

    def __str__(self) -> str:
        return (
            f"shoulder {'+' if self.shoulder > 0 else '-'}, "
            f"elbow {'+' if self.elbow > 0 else '-'}, "
            f"wrist {'+' if self.wrist > 0 else '-'}"
        )


ALL_BRANCHES = tuple(Branch(*signs) for signs in itertools.product((1, -1), repeat=3))


@dataclass(frozen=True)
class UrParameters:
    """The DH lengths of a UR arm, m (a1 = a4 = a5 = a6 = d2 = d3 = 0)."""

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_quaternion(quaternion_wxyz) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quaternion_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def forward_kinematics(parameters: UrParameters, q) -> tuple[np.ndarray, np.ndarray]:
    """Returns (R, p) of the flange (``tool0``) in the base frame at q."""
    P = parameters
    R = np.eye(3)
    p = np.zeros(3)
    steps = (
        (0.0, P.d1, math.pi / 2),
        (P.a2, 0.0, 0.0),
        (P.a3, 0.0, 0.0),
        (0.0, P.d4, math.pi / 2),
        (0.0, P.d5, -math.pi / 2),
        (0.0, P.d6, 0.0),
    )
    for angle, (a, d, alpha) in zip(q, steps):
        R = R @ _rot_z(angle)
        p = p + R @ np.array([a, 0.0, d])
        R = R @ _rot_x(alpha)
    return R, p


def branch_of(parameters: UrParameters, q) -> Branch:
    """The IK branch configuration `q` is on (a sign that is exactly zero,
    at a singularity, counts as +)."""
    q = np.asarray(q, dtype=float)
    R, p = forward_kinematics(parameters, q)
    wrist_centre = p - parameters.d6 * R[:, 2]
    phi = math.atan2(wrist_centre[1], wrist_centre[0])
    return Branch(
        shoulder=1 if math.cos(q[0] - phi) >= 0.0 else -1,
        elbow=1 if math.sin(q[2]) >= 0.0 else -1,
        wrist=1 if math.sin(q[4]) >= 0.0 else -1,
    )


def _clip_unit(value: float) -> float | None:
    """`value` clipped to [−1, 1], or None when it is outside by more than
    rounding."""
    if abs(value) > 1.0 + _REACH_ROUNDING:
        return None
    return min(1.0, max(-1.0, value))


def solve_branch(
    parameters: UrParameters, R, p, branch: Branch, q6_reference: float = 0.0
) -> np.ndarray | None:
    """Returns the joint solution (angles in (−π, π]) of flange pose (R, p)
    on `branch`, or None when the branch cannot reach it.

    At the wrist singularity (sin q5 = 0) only q4 + q6 (or q4 − q6) is
    determined; q6 is then `q6_reference`."""
    P = parameters
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    z6 = R[:, 2]
    wrist_centre = p - P.d6 * z6
    radius = math.hypot(wrist_centre[0], wrist_centre[1])
    if radius < abs(P.d4) or radius == 0.0:
        return None
    phi = math.atan2(wrist_centre[1], wrist_centre[0])
    offset = math.asin(P.d4 / radius)
    q1 = phi + offset if branch.shoulder > 0 else phi + math.pi - offset
    s1, c1 = math.sin(q1), math.cos(q1)
    # z1, the axis of joints 2-4, is (sin q1, −cos q1, 0); z6·z1 = cos q5.
    cos_q5 = _clip_unit(z6[0] * s1 - z6[1] * c1)
    if cos_q5 is None:
        return None
    q5 = branch.wrist * math.acos(cos_q5)
    s5 = math.sin(q5)
    # z1 seen from the flange frame is (s5·c6, −s5·s6, c5).
    w = R.T @ np.array([s1, -c1, 0.0])
    if abs(s5) < _WRIST_SINGULAR:
        q6 = float(q6_reference)
    else:
        q6 = math.atan2(-w[1] / s5, w[0] / s5)
    # The planar chain of joints 2-4 in frame 1: T14 = A1⁻¹ T06 A6⁻¹ A5⁻¹.
    R01 = _rot_z(q1) @ _rot_x(math.pi / 2)
    p01 = np.array([0.0, 0.0, P.d1])
    R56 = _rot_z(q6)
    R45 = _rot_z(q5) @ _rot_x(-math.pi / 2)
    R04 = R @ R56.T @ R45.T
    p05 = p - R @ np.array([0.0, 0.0, P.d6])
    p04 = p05 - R04 @ _rot_z(q5) @ np.array([0.0, 0.0, P.d5])
    R14 = R01.T @ R04
    p14 = R01.T @ (p04 - p01)
    x, y = p14[0], p14[1]
    cos_q3 = _clip_unit((x * x + y * y - P.a2 * P.a2 - P.a3 * P.a3) / (2 * P.a2 * P.a3))
    if cos_q3 is None:
        return None
    q3 = branch.elbow * math.acos(cos_q3)
    q2 = math.atan2(y, x) - math.atan2(
        P.a3 * math.sin(q3), P.a2 + P.a3 * math.cos(q3)
    )
    q234 = math.atan2(R14[1, 0], R14[0, 0])
    q4 = q234 - q2 - q3
    q = np.array([q1, q2, q3, q4, q5, q6])
    return np.arctan2(np.sin(q), np.cos(q))


def nearest_equivalent(q, reference, lower, upper) -> np.ndarray | None:
    """Returns the configuration equal to `q` modulo 2π per joint that is
    nearest `reference` inside [lower, upper], or None if a joint has no
    such angle."""
    q = np.asarray(q, dtype=float)
    reference = np.asarray(reference, dtype=float)
    turns = np.round((reference - q) / _TWO_PI)
    candidate = q + _TWO_PI * turns
    # The nearest turn may be out of the limits; step one turn inwards.
    candidate = np.where(candidate > upper, candidate - _TWO_PI, candidate)
    candidate = np.where(candidate < lower, candidate + _TWO_PI, candidate)
    if np.any(candidate > upper) or np.any(candidate < lower):
        return None
    return candidate


class IkCandidate(NamedTuple):
    branch: Branch
    # The solution, wrapped nearest the reference within the limits (n,).
    q: np.ndarray


class UrArmIk:
    """Closed-form IK of the end effector of an ``ArmKinematics`` (its tool
    offset included) whose arm is a UR-type chain.

    Args:
        parameters: the arm's DH lengths.
        position_limits: (lower, upper) joint limits (n,).
        p_TE: the end effector's offset from the flange, in the flange frame.
    """

    def __init__(self, parameters: UrParameters, position_limits, p_TE=(0.0, 0.0, 0.0)):
        self._parameters = parameters
        self._lower = np.asarray(position_limits[0], dtype=float)
        self._upper = np.asarray(position_limits[1], dtype=float)
        self._p_TE = np.asarray(p_TE, dtype=float).reshape(3)

    @classmethod
    def from_kinematics(cls, kinematics: ArmKinematics) -> UrArmIk:
        """Reads the DH lengths off the arm's plant and checks them.

        Raises:
            ValueError: if the arm is not a six-joint UR-type chain (its
                forward kinematics differs from the DH model's).
        """
        if kinematics.num_positions != 6:
            raise ValueError(
                "closed-form IK needs a six-joint UR-type arm, got "
                f"{kinematics.num_positions} joints"
            )
        parameters = _read_parameters(kinematics)
        ik = cls(parameters, kinematics.position_limits(), kinematics.p_TE)
        rng = np.random.default_rng(0)
        lower, upper = kinematics.position_limits()
        for _ in range(8):
            q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
            R, p = ik.end_effector_pose(q)
            X = kinematics.transform(q)
            if not (
                np.allclose(R, X.rotation().matrix(), atol=_MODEL_CHECK_TOLERANCE)
                and np.allclose(p, X.translation(), atol=_MODEL_CHECK_TOLERANCE)
            ):
                raise ValueError(
                    "closed-form IK needs a UR-type arm: the model's forward "
                    "kinematics does not match the UR DH structure"
                )
        return ik

    @property
    def parameters(self) -> UrParameters:
        return self._parameters

    def end_effector_pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(R, p) of the end effector at q, in the base frame W."""
        R, p = forward_kinematics(self._parameters, q)
        return R, p + R @ self._p_TE

    def branch(self, q) -> Branch:
        """The IK branch of configuration q."""
        return branch_of(self._parameters, q)

    def _flange_pose(self, X) -> tuple[np.ndarray, np.ndarray]:
        X = np.asarray(X, dtype=float)
        R = rotation_from_quaternion(X[3:7])
        return R, X[:3] - R @ self._p_TE

    def solve(self, X, branch: Branch, reference) -> np.ndarray | None:
        """The solution of pose X (7,) on `branch`, wrapped nearest
        `reference` within the joint limits; None if there is none."""
        R, p = self._flange_pose(X)
        reference = np.asarray(reference, dtype=float)
        q = solve_branch(self._parameters, R, p, branch, q6_reference=reference[5])
        if q is None:
            return None
        return nearest_equivalent(q, reference, self._lower, self._upper)

    def candidates(self, X, reference) -> list[IkCandidate]:
        """Every solution of pose X (up to eight, one per branch), each
        wrapped nearest `reference` within the joint limits."""
        R, p = self._flange_pose(X)
        reference = np.asarray(reference, dtype=float)
        found = []
        for branch in ALL_BRANCHES:
            q = solve_branch(self._parameters, R, p, branch, q6_reference=reference[5])
            if q is None:
                continue
            q = nearest_equivalent(q, reference, self._lower, self._upper)
            if q is not None:
                found.append(IkCandidate(branch, q))
        return found

    def nearest(self, X, reference, weights=None) -> IkCandidate | None:
        """The solution of pose X nearest `reference` (weighted squared
        joint distance, `weights` (n,) or uniform); None when X is out of
        reach."""
        found = self.candidates(X, reference)
        if not found:
            return None
        reference = np.asarray(reference, dtype=float)
        w = np.ones(reference.size) if weights is None else np.asarray(weights, float)
        return min(found, key=lambda c: float(w @ (c.q - reference) ** 2))


def _read_parameters(kinematics: ArmKinematics) -> UrParameters:
    """The DH lengths of the arm, read from the poses of its joint frames
    at q = 0 relative to their parents' (the URDF of a UR arm states them
    directly)."""
    plant = kinematics.plant
    joints = [
        plant.get_joint(index)
        for index in plant.GetJointIndices()
        if plant.get_joint(index).num_positions() == 1
    ]
    if len(joints) != 6:
        raise ValueError(
            f"closed-form IK needs six revolute joints, got {len(joints)}"
        )
    offsets = [
        joint.frame_on_parent().GetFixedPoseInBodyFrame().translation()
        for joint in joints
    ]
    # The flange in the last joint's child body (tool0 may be a body welded
    # to it or a frame on it).
    flange = plant.CalcRelativeTransform(
        plant.CreateDefaultContext(),
        joints[-1].child_body().body_frame(),
        plant.GetFrameByName("tool0"),
    ).translation()
    # Joint i+1's origin in joint i's frame: (a_i, 0, 0) or (0, 0, d_i)
    # rotated by Rx(α_i), which keeps x and maps z to ±y/z.
    return UrParameters(
        d1=float(offsets[1][2]),
        a2=float(offsets[2][0]),
        a3=float(offsets[3][0]),
        d4=float(offsets[4][2]),
        d5=float(offsets[5][2]),
        d6=float(flange[2]),
    )
