"""calibra retarget DATASET --out DIR: absolute end-effector poses to local-frame deltas."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.transforms.retarget import QUAT_ORDERS
from calibra.transforms.retarget_dataset import FORMATS
from calibra.transforms.retarget_dataset import retarget as run_retarget


@common.handle_errors
@common.dataset_options()
def retarget(
    dataset: common.Source,
    out: Annotated[Path, typer.Option("--out", "-o", help="The new dataset's folder (new or empty).")],
    quat_order: Annotated[str | None, typer.Option(
        "--quat-order", help="xyzw or wxyz (default: what the source says; Isaac Lab is wxyz).")] = None,
    pad: Annotated[bool, typer.Option("--pad", help="Keep T rows: a zero delta on the last frame.")] = False,
    out_format: Annotated[str, typer.Option("--out-format", help="lerobot (v3.0, audited) or npz.")] = "lerobot",
    gripper_dims: common.GripperDims = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Turn absolute end-effector poses [x, y, z, quaternion] into deltas [dx, dy, dz, droll, dpitch,
    dyaw] in the previous pose's frame (intrinsic XYZ, radians), gripper dimensions carried over,
    and measure the round-trip drift. The poses are the action's first seven values, or, with
    --obs-key-pos and --obs-key-quat, those observation keys. The source is never modified.

    Example: calibra retarget ../shared/data/isaaclab_hdf5_franka_stack_cube/datasets/dataset.hdf5
    --obs-key-pos eef_pos --obs-key-quat eef_quat --gripper-dims 6 --out franka_deltas
    """
    if quat_order is not None and quat_order not in QUAT_ORDERS:
        raise typer.BadParameter(f"'{quat_order}' is not one of {', '.join(QUAT_ORDERS)}", param_hint="--quat-order")
    if out_format not in FORMATS:
        raise typer.BadParameter(f"'{out_format}' is not one of {', '.join(FORMATS)}", param_hint="--out-format")
    role = "state" if src.options.get("obs_key_pos") or src.options.get("obs_key_quat") else "action"
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = run_retarget(ds, out, role, quat_order, pad, out_format, common.parse_dims(gripper_dims))
    audit = None
    if out_format == "lerobot":
        with common.opened(str(out), common.SourceArgs(src.workspace), quiet=True) as new:
            report = new.audit()
            audit = {"n_episodes": report["dataset"]["n_episodes"], "action_dim": report["dataset"]["action_dim"],
                     "findings": len(report["findings"])}
        result["audit"] = audit
    if json_out:
        common.print_json(result)
        return
    d = result["round_trip_drift"]
    common.out.print(f"retargeted {result['episodes_converted']} episodes ({len(result['episodes_skipped'])} "
                     f"skipped) from the {result['poses_from']}'s poses ({result['quat_order']}): actions "
                     f"{result['action_shape']} = {', '.join(result['action_names'])}", highlight=False, soft_wrap=True)
    common.out.print(f"round trip: max position error {d['max_position'] * 1000:.3g} mm (source units x 1000), "
                     f"max rotation error {d['max_rotation_rad'] * 57.29577951308232:.3g} degrees", highlight=False)
    for s in result["episodes_skipped"][:10]:
        common.out.print(f"  skipped episode {s['episode_index']}: {s['why']}", highlight=False)
    if audit:
        common.out.print(f"audited the output: {audit['n_episodes']} episodes, {audit['action_dim']}-D actions, "
                         f"{audit['findings']} findings (calibra audit {out})", highlight=False)
    common.out.print(f"written to {out}", highlight=False)
