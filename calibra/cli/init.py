"""calibra init: scaffold a project file (calibra.yml) and its checks/ folder."""

from pathlib import Path
from typing import Annotated

import jinja2
import typer

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.project import config

TEMPLATES = Path(__file__).resolve().parents[1] / "project" / "templates"


@common.handle_errors
def init(
    folder: Annotated[Path, typer.Argument(help="Where to write calibra.yml (default: here).")] = Path("."),
    dataset: Annotated[list[str] | None, typer.Option(
        "--dataset", "-d", help="A dataset to list: PATH or NAME=PATH (repeatable).")] = None,
    reference: Annotated[str | None, typer.Option(help="A reference profile to hold every dataset against.")] = None,
) -> None:
    """Write calibra.yml with example checks (and checks/ with an example SQL check) for `calibra run`.

    Example: calibra init --dataset grape=../shared/data/lerobot_v30_piper_act_grape
    """
    target = folder / config.PROJECT_FILES[0]
    if target.exists():
        raise BadInput(target, "exists already: edit it, or init another folder")
    entries = []
    for item in dataset or []:
        name, sep, source = item.partition("=")
        if not sep:
            name, source = Path(item).name or "dataset", item
        entries.append({"name": name, "source": source, "reference": reference})
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), keep_trailing_newline=True)
    text = env.get_template("calibra.yml.j2").render(name=folder.resolve().name, datasets=entries)
    ws.write_text(target, text)
    checks = folder / "checks" / "short_episodes.sql"
    if not checks.exists():
        ws.write_text(checks, (TEMPLATES / "short_episodes.sql").read_text())
    common.out.print(f"wrote {target} and {checks}; run it with `calibra run {folder}`", highlight=False)
