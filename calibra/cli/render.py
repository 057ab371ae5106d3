"""Rich renderings shared by commands that print the audit (audit, demo)."""

from rich.panel import Panel
from rich.table import Table
from rich.text import Text

SEVERITY_STYLE = {"critical": "bold red", "warning": "yellow", "info": "cyan"}


def fmt(value, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        if value == 0:
            return "0"
        return f"{value:.{digits}g}"
    return str(value)


def _rate(d: dict) -> str:
    if d["fps"] is not None:
        return fmt(d["fps"])
    rates = d.get("episode_fps") or {}
    return f"{fmt(rates.get('min'), 3)}–{fmt(rates.get('max'), 3)} (differs by episode)"


def summary_panel(d: dict) -> Panel:
    lines = [
        f"[bold]{d['name']}[/]  ({d['format']} {d['format_version']}, robot {d.get('robot') or 'unknown'})",
        f"source     {d['source']}",
        f"episodes   {d['n_episodes']:,}    frames {d['n_frames']:,}    fps {_rate(d)}",
        f"action     '{d['action_key']}' ({d['action_dim']}-D)    "
        f"state '{d['state_key'] or 'none'}' ({d['state_dim'] or 0}-D)",
    ]
    images = d.get("image_columns") or []
    lines.append(f"images     {', '.join(images) + ' — present, never read' if images else 'none'}")
    for note in d.get("key_notes") or []:
        lines.append(f"[dim]note       {note}[/]")
    return Panel("\n".join(lines), title="Calibra audit", title_align="left", expand=False)


def findings_table(findings: list[dict]) -> Table | None:
    if not findings:
        return None
    t = Table(title="Findings", title_justify="left", show_lines=False)
    t.add_column("severity")
    t.add_column("check")
    t.add_column("what", overflow="fold")
    for f in findings:
        style = SEVERITY_STYLE.get(f["severity"], "")
        where = f" (episode {f['episode_index']})" if f.get("episode_index") is not None else ""
        t.add_row(Text(f["severity"], style=style), f["check"], f["message"] + where)
    return t


def metrics_table(metrics: list[dict]) -> Table:
    t = Table(title="Metrics (dataset mean over episodes, 95% bootstrap interval; ↓ lower is better)",
              title_justify="left")
    t.add_column("metric", no_wrap=True)
    t.add_column("mean", justify="right", no_wrap=True)
    t.add_column("95% interval", justify="right", no_wrap=True)
    t.add_column("n", justify="right")
    t.add_column("", justify="center")  # which way is better
    arrows = {"lower": "↓", "higher": "↑"}
    analyzer = None
    for m in metrics:
        if m["analyzer"] != analyzer:
            analyzer = m["analyzer"]
            t.add_row(Text(analyzer.replace("_", " "), style="bold"), "", "", "", "")
        t.add_row("  " + m["metric"], fmt(m["mean"]), f"[{fmt(m['ci_low'])}, {fmt(m['ci_high'])}]",
                  str(m["n_episodes"]), arrows.get(m["better"], "·"))
    return t


# What the outliers view keeps (sql/outliers.sql), as the tables say it.
OUTLIER_RULE = ("modified |z| > 3.5; or, where most episodes share one value (MAD 0), any difference from it "
                "beyond the metric's negligible")


def outliers_table(outliers: list[dict], n_flagged: int) -> Table | None:
    if not outliers:
        return None
    t = Table(title=f"Episodes that stand out ({n_flagged} in a worse direction)", title_justify="left",
              caption=OUTLIER_RULE, caption_justify="left")
    for col in ("episode", "metric", "value", "dataset median", "modified z", ""):
        t.add_column(col, justify="right" if col not in ("metric", "") else "left", no_wrap=col == "metric")
    for o in outliers:
        mark = Text("worse", style="yellow") if o["is_worse"] else Text("unusual", style="dim")
        z = f"{o['modified_z']:+.1f}" if o["rule"] == "modified_z" else "MAD 0"
        t.add_row(str(o["episode_index"]), o["metric"], fmt(o["value"]), fmt(o["median"]), z, mark)
    return t


def materialisation_line(m: dict, landing_reused: bool | None = None) -> str:
    reused = len(m["reused_columns"])
    total = reused + len(m["recomputed_columns"])
    parts = [f"metric columns reused {reused}/{total}"]
    by_reason: dict[str, list[str]] = {}
    for name in m["recomputed_columns"]:
        by_reason.setdefault(m.get("reasons", {}).get(name, ""), []).append(name)
    for reason, names in by_reason.items():
        what = f"all {len(names)}" if len(names) == total else ", ".join(names)
        parts.append(f"computed {what}" + (f" ({reason})" if reason else ""))
    parts.append(f"episodes computed {m['computed_episodes']}, reused {m['reused_episodes']}")
    if m.get("dropped_episodes"):
        parts.append(f"dropped {m['dropped_episodes']}")
    return "; ".join(parts)


def print_audit(console, report: dict) -> None:
    console.print(summary_panel(report["dataset"]))
    for table in (findings_table(report["findings"]), metrics_table(report["metrics"]),
                  outliers_table(report["outliers"], report["n_flagged_outliers"])):
        if table is not None:
            console.print(table)
    level = report.get("dataset_level") or {}
    if level:
        console.print(f"lengths    min {fmt(level['length_min'])}, median {fmt(level['length_median'])}, "
                      f"max {fmt(level['length_max'])}; short episodes {fmt(level['short_episode_fraction'])}; "
                      f"near-duplicate pairs {level['near_duplicate_pairs']}; "
                      f"trajectory diversity {fmt(level['trajectory_diversity'])}", highlight=False)
    short = report.get("short_for_policy")
    if short:
        eps = ", ".join(str(r["episode_index"]) for r in short["episodes"][:20]) or "none"
        console.print(f"{short['policy']} (chunk {short['chunk']}): {len(short['episodes'])} episode(s) "
                      f"shorter than one chunk: {eps}", highlight=False)
    line = materialisation_line(report["materialisation"])
    elapsed = report.get("elapsed_s")
    console.print(f"[dim]{line}" + (f"; {elapsed:.2f} s" if elapsed is not None else "") +
                  f"\nworkspace {report['dataset']['workspace']}[/]")
