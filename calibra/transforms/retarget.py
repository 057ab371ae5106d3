"""retarget: absolute end-effector poses [x, y, z, quaternion] to local-frame deltas
[dx, dy, dz, droll, dpitch, dyaw] in the previous pose's frame (intrinsic XYZ, radians), the
gripper dimensions carried over; and the way back, which measures the round-trip drift."""

from __future__ import annotations

from scipy.spatial.transform import Rotation

from calibra.lazy import np

QUAT_ORDERS = ("xyzw", "wxyz")
EULER = "XYZ"  # upper case: intrinsic rotations in scipy


def rotations(quat: np.ndarray, order: str) -> Rotation:
    q = np.asarray(quat, dtype=np.float64)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]] if order == "wxyz" else q)


def to_deltas(pos: np.ndarray, quat: np.ndarray, order: str) -> np.ndarray:
    """(T, 3) positions and (T, 4) quaternions -> (T-1, 6) deltas, each in the previous pose's frame."""
    pos = np.asarray(pos, dtype=np.float64)
    r = rotations(quat, order)
    previous, current = r[:-1], r[1:]
    dp = previous.inv().apply(pos[1:] - pos[:-1])
    dr = (previous.inv() * current).as_euler(EULER)
    return np.hstack([dp, dr])


def integrate(first_pos: np.ndarray, first_quat: np.ndarray, deltas: np.ndarray, order: str):
    """The absolute trajectory the deltas give from the first pose: (T, 3) positions and rotations."""
    pos = [np.asarray(first_pos, dtype=np.float64)]
    rot = [rotations(np.asarray(first_quat)[None, :], order)[0]]
    for d in np.asarray(deltas, dtype=np.float64):
        pos.append(pos[-1] + rot[-1].apply(d[:3]))
        rot.append(rot[-1] * Rotation.from_euler(EULER, d[3:]))
    return np.array(pos), Rotation.concatenate(rot)


def drift(pos: np.ndarray, quat: np.ndarray, deltas: np.ndarray, order: str) -> tuple[float, float]:
    """Max position error (same units as pos) and rotation error (radians) of the round trip."""
    back_pos, back_rot = integrate(pos[0], quat[0], deltas, order)
    position = float(np.abs(back_pos - np.asarray(pos, dtype=np.float64)).max()) if len(pos) else 0.0
    angle = float((back_rot.inv() * rotations(quat, order)).magnitude().max()) if len(pos) else 0.0
    return position, angle
