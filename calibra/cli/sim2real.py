"""calibra sim2real SIM REAL: the distribution, smoothness, rate, length and dynamics gaps."""

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common, pair, render
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.reports import sim2real as report


def _print(r: dict) -> None:
    common.out.print(f"[bold]{r['risk']}[/] sim-to-real risk · Pre-training Alignment Index {r['pai']:.0f}%"
                     + (f" · {r['summary']}" if r["summary"] else ""), highlight=False)
    t = Table(title="Components (score 1 = no gap)", title_justify="left")
    for col in ("component", "score", "level", "weight"):
        t.add_column(col, justify="left" if col in ("component", "level") else "right")
    for name, c in r["components"].items():
        t.add_row(name, render.fmt(c["score"], 3), c["level"], f"{c['weight']:g}")
    common.out.print(t)
    for role in ("action", "state"):
        rows = r["dimensions"][role]
        if not rows:
            continue
        d = Table(title=f"{role} dimensions ({r['matching'][role]['by']})", title_justify="left")
        for col in ("dimension", "W1 / real std", "KS", "KL(sim‖real)", "coverage"):
            d.add_column(col, justify="left" if col == "dimension" else "right", no_wrap=col == "dimension")
        for row in sorted(rows, key=lambda x: -x["ks"])[:12]:
            d.add_row(row["dimension"], render.fmt(row["w1_in_real_std"], 3), render.fmt(row["ks"], 3),
                      render.fmt(row["kl_sim_real"], 3), render.fmt(row["coverage"], 3))
        common.out.print(d)
    j = r["joint"]
    if j.get("energy") is not None:
        common.out.print(f"joint test: energy distance {j['energy']:.4g} (H {j['h']:.3f}), permutation p "
                         f"{j['p_value']:.3g}, on {j['n'][0]} + {j['n'][1]} sampled frames", highlight=False)
    dyn = r["dynamics"]
    if dyn.get("ratio") is not None:
        common.out.print(f"dynamics: a linear next-state model fitted on sim errs {dyn['ratio']:.3g}x as much on "
                         "held-out real episodes as on held-out sim ones", highlight=False)
    pair.print_steps_and_notes(r)


@common.handle_errors
def sim2real(
    sim: Annotated[str, typer.Argument(help="The simulated dataset (any format).")],
    real: Annotated[str, typer.Argument(help="The real dataset (any format).")],
    sim_option: Annotated[list[str] | None, typer.Option(
        "--sim-option", help="How to read SIM: KEY=VALUE (fps=20, action_topic=/cmd, …), repeatable.")] = None,
    real_option: Annotated[list[str] | None, typer.Option(
        "--real-option", help="How to read REAL, likewise.")] = None,
    select_nearest: Annotated[int | None, typer.Option(
        "--select-nearest", min=1,
        help="Keep the K sim episodes nearest the real distribution as SIM's coreset.")] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write the report (JSON) here.")] = None,
    workspace: common.Workspace = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Compare a simulated dataset with a real one: per shared dimension W1, KS, KL and coverage,
    a joint energy test, smoothness, control-rate, episode-length and dynamics gaps, an overall
    risk and a Pre-training Alignment Index. Exit 0 LOW or MEDIUM, 1 HIGH, 2 CRITICAL.

    Example: calibra sim2real ../shared/data/isaaclab_hdf5_franka_stack_cube/datasets/dataset.hdf5
    ../shared/data/lerobot_v21_unitree_g1_inspire
    """
    options = pair.parse(sim_option, "--sim-option"), pair.parse(real_option, "--real-option")
    with pair.opened_pair(sim, real, *options, workspace, json_out, ("sim", "real")) as (s, r):
        with common.progress(not json_out) as step:
            step("comparing the two catalogs (quantiles, bins, samples)")
            result = report.compare(s, r)
        if select_nearest:
            if select_nearest > s.info["n_episodes"]:
                raise BadInput(sim, f"--select-nearest {select_nearest}: it has {s.info['n_episodes']} episodes")
            nearest = report.nearest_episodes(s, r, select_nearest)
            result["selected"] = s.save_coreset([e["episode_index"] for e in nearest], "sim2real-nearest",
                                                {"k": select_nearest, "real": r.info["source"]})
            result["selected"]["episodes"] = nearest
    if out:
        ws.write_text(out, common.to_json(result) + "\n")
    if json_out:
        common.print_json(result)
    else:
        _print(result)
        if select_nearest:
            common.out.print(f"kept the {select_nearest} sim episodes nearest the real distribution as the coreset "
                             f"table of {sim}: {result['selected']['keep_episode_ids'][:20]}", highlight=False)
    raise typer.Exit(result["exit_code"])
