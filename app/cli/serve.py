"""``robot-builder serve``: the browser builder, one process behind one address."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.files import PARTS_DIR, ROBOTS_DIR

DEFAULT_ROBOT = ROBOTS_DIR / "puma.json"
#: Largest websocket message uvicorn accepts (viser renders come back through it).
WS_MAX_SIZE = 64 * 2**20


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.server.main import create_app
    from app.server.routers.library import load_robot, save_name
    from app.server.state import EditSession
    from app.server.viewer import Viewer

    path = Path(args.file or DEFAULT_ROBOT)
    assembly = load_robot(path, PARTS_DIR)
    # A file from robots/ is saved back there under its name; any other is "save as".
    file = save_name(path) if path.resolve().parent == ROBOTS_DIR.resolve() else None
    session = EditSession(assembly, file=file)
    viewer = Viewer(session, host="127.0.0.1", port=args.viser_port)
    app = create_app(session, viewer=viewer)
    shown = "127.0.0.1" if args.host in {"0.0.0.0", "::"} else args.host
    print(f"Robot Builder: open http://{shown}:{args.port}/  ({assembly.name}, {path})", flush=True)
    try:
        uvicorn.run(
            app, host=args.host, port=args.port, log_level="warning", ws_max_size=WS_MAX_SIZE
        )
    finally:
        viewer.close()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="open the builder in the browser (page, API and 3D view on one port)",
        description="Serve the builder page, its JSON API (docs at /docs) and the viser 3D "
        "view, all at one address.",
    )
    p.add_argument("file", nargs="?", help=f"assembly to open (default {DEFAULT_ROBOT.name} "
                   "from robots/)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port of the page (default 8000)")
    p.add_argument(
        "--viser-port",
        type=int,
        default=0,
        help="internal port of viser, proxied through --port (default: any free port)",
    )
    p.set_defaults(run=_serve)
