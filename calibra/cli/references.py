"""calibra references: list the reference profiles, shipped and the user's."""

from rich.table import Table

from calibra.cli import common, render
from calibra.reports import references as refs


@common.handle_errors
def references(json_out: common.JsonFlag = False, workspace: common.Workspace = None) -> None:
    """List the reference profiles that --reference accepts.

    Example: calibra references --json
    """
    found = refs.all_references(workspace)
    rows = [{"name": name, "source": p.get("source"), "format": p.get("format"), "robot": p.get("robot"),
             "control_mode": p.get("control_mode"), "fps": p.get("fps"), "n_episodes": p.get("n_episodes"),
             "n_frames": p.get("n_frames"), "created": p.get("created"), "path": p["path"]}
            for name, p in sorted(found.items())]
    if json_out:
        common.print_json(rows)
        return
    if not rows:
        common.out.print("no reference profiles yet: make one with calibra profile DATASET --name NAME")
        return
    t = Table(title=f"{len(rows)} reference profiles", title_justify="left", box=None)
    t.add_column("name", no_wrap=True)
    for col in ("format", "control", "fps", "episodes"):
        t.add_column(col, justify="right" if col in ("fps", "episodes") else "left", no_wrap=True)
    for r in rows:
        t.add_row(r["name"], r["format"], r["control_mode"], render.fmt(r["fps"], 3), f"{r['n_episodes']:,}")
    common.out.print(t)
