"""calibra serve: the workspace's datasets over a REST API and a dashboard, on localhost by default."""

from typing import Annotated

import typer

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.errors import BadInput

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


@common.handle_errors
def serve(
    port: Annotated[int, typer.Option("--port", min=1, max=65535, help="The port to listen on.")] = 7842,
    host: Annotated[str, typer.Option("--host", help="The address to bind: 127.0.0.1 (this machine only) by "
                                                     "default; 0.0.0.0 opens it to the network.")] = "127.0.0.1",
    workspace: common.Workspace = None,
) -> None:
    """Serve the workspace's landed datasets: a dashboard at /, the REST API under /api/v1 (OpenAPI
    schema at /openapi.json, interactive docs at /docs) with a read-only SQL endpoint.

    Example: calibra serve --port 7842   (then open http://127.0.0.1:7842/)
    """
    try:
        import uvicorn

        from calibra.serve.app import create_app
    except ImportError:
        raise BadInput("calibra serve", "needs FastAPI and uvicorn: pip install 'calibra-robotics[serve]'") from None
    home = ws.home(workspace)
    if host not in LOCAL_HOSTS:
        common.err.print(f"[yellow]warning:[/] binding {host}: anyone who can reach this machine on port {port} "
                         "can read every dataset in the workspace (there is no authentication)")
    common.err.print(f"serving {len(ws.landed_folders(home))} dataset(s) of {home} at http://{host}:{port}/ "
                     "(Ctrl-C stops)")
    # On this machine only, a request must name it: a rebinding page's Host header is refused.
    hosts = [*LOCAL_HOSTS, "[::1]"] if host in LOCAL_HOSTS else None
    uvicorn.run(create_app(home, allowed_hosts=hosts), host=host, port=port, log_level="warning")
