"""calibra retarget on a landed dataset: every episode's absolute end-effector poses (the action's
first seven values, or the state landed from --obs-key-pos / --obs-key-quat) turned into
local-frame deltas, written as LeRobot v3.0 (then audited) or one .npz per episode, with the
round-trip drift measured on every episode."""

from __future__ import annotations

from pathlib import Path

from calibra.dataset import Dataset
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import np, pa
from calibra.transforms import episode_arrays, output
from calibra.transforms import retarget as math_
from calibra.transforms.retarget import QUAT_ORDERS

FORMATS = ("lerobot", "npz")
DELTA_NAMES = ["dx", "dy", "dz", "droll", "dpitch", "dyaw"]
UNIT_QUATERNION = 1e-3  # |q| further from 1 than this: not a quaternion, the episode is skipped
MANIFEST = "retarget_manifest.json"


def quat_order(ds: Dataset, asked: str | None) -> str:
    """The quaternion layout: as asked, else what the source says (Isaac Lab stores w first)."""
    if asked is not None:
        if asked not in QUAT_ORDERS:
            raise BadInput(asked, f"--quat-order is one of {', '.join(QUAT_ORDERS)}")
        return asked
    env = str((ds.info.get("declared") or {}).get("env_name") or "")
    if env.startswith("Isaac"):
        return "wxyz"
    raise BadInput(ds.info["source"], "does not say how its quaternions are laid out: pass --quat-order xyzw or wxyz")


def convert(ds: Dataset, role: str, order: str, carried: list[int], pad: bool) -> tuple[dict, dict, list]:
    """episode -> its new actions (T-1 or T, 6+g) with the timestamps and states of the frames kept,
    the drift per episode, and the episodes skipped."""
    width = int(ds.info.get(f"{role}_dim") or 0)
    if width < 7:
        raise BadInput(ds.info["source"], f"its {role} has {width} values: a pose needs 7 (x, y, z and a "
                                          "quaternion); name the pose keys with --obs-key-pos / --obs-key-quat")
    converted, drifts, skipped = {}, {}, []
    for e in episode_arrays.episodes(ds):
        ep, pose, action = e.episode, e.role(role), e.action
        if pose is None or not pose.shape[1]:
            raise BadInput(ds.info["source"], f"has no {role} to read poses from")
        if len(pose) < 2 or not e.complete or not np.isfinite(pose[:, :7]).all():
            skipped.append({"episode_index": ep, "why": "fewer than 2 frames" if len(pose) < 2 else "missing values"})
            continue
        quat = pose[:, 3:7]
        if np.abs(np.linalg.norm(quat, axis=1) - 1).max() > UNIT_QUATERNION:
            skipped.append({"episode_index": ep, "why": "values 3-6 are not unit quaternions"})
            continue
        deltas = math_.to_deltas(pose[:, :3], quat, order)
        drifts[ep] = math_.drift(pose[:, :3], quat, deltas, order)
        # delta i moves frame i's pose to frame i+1's: it is frame i's action; the gripper is frame i's
        grip = action[:-1, carried] if carried and action is not None else np.zeros((len(deltas), 0))
        rows = np.hstack([deltas, grip])
        if pad:
            rows = np.vstack([rows, np.hstack([np.zeros(6), action[-1, carried] if carried else []])])
        n = len(rows)
        converted[ep] = {"actions": rows, "timestamps": e.t[:n], "states": e.state[:n]}
    return converted, drifts, skipped


def _write_lerobot(ds: Dataset, converted: dict, out: Path, names: list[str]) -> dict:
    def transform(ep: int, table: pa.Table) -> pa.Table:
        rows = converted[ep]["actions"]
        n = len(rows)
        table = table.slice(0, n)
        action = pa.FixedSizeListArray.from_arrays(pa.array(rows.astype(np.float32).ravel()), rows.shape[1])
        table = table.set_column(table.column_names.index("action"), "action", action)
        return table.set_column(table.column_names.index("frame_index"), "frame_index",
                                pa.array(np.arange(n, dtype=np.int64)))

    features = {"action": {"dtype": "float32", "shape": [len(names)], "names": names}}
    # one frame fewer (or a padded last frame): the videos and images no longer line up
    features.update({f["name"]: None for f in ds.info["features"] if f["kind"] in ("video", "image")})
    return ds.export(sorted(converted), out, "v3.0", transform=transform, features=features)


def retarget(ds: Dataset, out, role: str = "action", order: str | None = None, pad: bool = False,
             fmt: str = "lerobot", gripper_dims: list[int] | None = None) -> dict:
    """Convert every episode; write ``out``; return the summary (what `calibra retarget --json` prints)."""
    if fmt not in FORMATS:
        raise BadInput(fmt, f"--format is one of {', '.join(FORMATS)}")
    out = output.check_new(out)
    order = quat_order(ds, order)
    action_dim = int(ds.info.get("action_dim") or 0)
    if gripper_dims is None:
        gripper_dims = list(range(7, action_dim)) if role == "action" else list(ds.info.get("gripper_dims") or [])
    bad = [d for d in gripper_dims if not 0 <= d < action_dim]
    if bad:
        raise BadInput(ds.info["source"], f"--gripper-dims {bad[0]}: the action has {action_dim} dimensions")
    converted, drifts, skipped = convert(ds, role, order, gripper_dims, pad)
    if not converted:
        raise BadInput(ds.info["source"], f"no episode could be converted ({skipped[:3]})")
    names = DELTA_NAMES + [f"gripper[{d}]" for d in gripper_dims]
    with output.building(out) as folder:
        written = None
        if fmt == "lerobot":
            written = _write_lerobot(ds, converted, folder, names)
        else:
            output.write_npz(folder, converted)
        manifest = _manifest(ds, role, order, names, pad, fmt, converted, drifts, skipped)
        ws.write_json(folder / MANIFEST, manifest)
    if written:
        manifest["export"] = {**written, "path": str(out)}
    return manifest


def _manifest(ds: Dataset, role, order, names, pad, fmt, converted, drifts, skipped) -> dict:
    return {
        "source": ds.info["source"], "poses_from": role, "quat_order": order, "euler": "intrinsic XYZ, radians",
        "action_names": names, "padded": pad, "format": fmt,
        "episodes_converted": len(converted), "episodes_skipped": skipped,
        "action_shape": f"(T{'' if pad else '-1'}, {len(names)})",
        "units": "positions in the source's units (metres for Isaac Lab and robomimic), angles in radians",
        "round_trip_drift": {"max_position": max(p for p, _ in drifts.values()),
                             "max_rotation_rad": max(r for _, r in drifts.values())},
        "per_episode": {str(e): {"frames": len(converted[e]["actions"]), "drift_position": p, "drift_rotation_rad": r}
                        for e, (p, r) in drifts.items()},
    }
