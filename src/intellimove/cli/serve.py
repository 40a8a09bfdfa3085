"""``serve``: maps and buildings behind HTTP and a WebSocket, for robots that are running."""

from __future__ import annotations

import gc
import ipaddress
import os
from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ._output import PATH, out

#: Where the token comes from when no --token-file is given.
TOKEN_ENV = "INTELLIMOVE_TOKEN"


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def read_token(token_file: Path | None) -> str | None:
    """The bearer token: the first line of ``token_file``, else ``$INTELLIMOVE_TOKEN``, else none.
    A token must be at least 16 characters of printable ASCII without spaces."""
    if token_file is not None:
        try:
            lines = token_file.read_text(encoding="utf-8").strip().splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise IntelliMoveError(f"{token_file}: cannot read the token file ({err})") from None
        token = lines[0].strip() if lines else ""
        where = str(token_file)
    else:
        token, where = os.environ.get(TOKEN_ENV, "").strip(), TOKEN_ENV
        if not token:
            return None
    if len(token) < 16 or not all(33 <= ord(c) < 127 for c in token):
        raise IntelliMoveError(f"{where}: a token must be at least 16 printable ASCII characters without spaces")
    return token


@click.command("serve")
@click.argument("paths", nargs=-1, required=True, type=PATH)
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on; anything but loopback needs a token.")
@click.option("--port", type=click.IntRange(1, 65535), default=8000, show_default=True)
@click.option("--token-file", type=PATH, help=f"File whose first line is the bearer token (else ${TOKEN_ENV}).")
@click.option("--robot-radius", type=float, default=None, help="Robot radius in metres (default: each map's).")
@click.option("--foxglove", "foxglove_port", type=click.IntRange(1, 65535), is_flag=False, flag_value=8765,
              default=None, help="Also serve the maps to Foxglove on this WebSocket port of 127.0.0.1 "
              "(default 8765; needs the 'foxglove' extra).")
@click.option("--record", type=PATH, default=None, help="Record everything published to Foxglove in this MCAP file.")
def serve(paths: tuple[Path, ...], host: str, port: int, token_file: Path | None, robot_radius: float | None,
          foxglove_port: int | None, record: Path | None) -> None:
    """Serve each PATH (a bundle or a building folder, under its folder name): plans, layers,
    detections, edits and robots under /api/v1, events on a WebSocket, the page at /.
    Every change is on disk before it is acknowledged (docs/service.md)."""
    token = read_token(token_file)
    if token is None and not _loopback(host):
        raise IntelliMoveError(f"--host {host}: serving beyond this machine needs a token "
                               f"(--token-file FILE or ${TOKEN_ENV})")
    try:
        import uvicorn
    except ImportError:
        raise IntelliMoveError("serving maps needs the 'serve' extra: pip install 'intellimove[serve]'") from None
    from ..live import open_services
    from ..service import create_app, page_folder

    if record is not None:
        from ..io.atomic import check_output_path

        check_output_path(record, "--record")
        if record.exists():
            raise IntelliMoveError(f"{record}: exists; --record writes a new MCAP file")
    services = open_services(paths, robot_radius=robot_radius)
    bridge = None
    if foxglove_port is not None or record is not None:
        from ..service.foxglove import FoxgloveBridge

        bridge = FoxgloveBridge(services, host="127.0.0.1", port=foxglove_port, record=record)
        if foxglove_port is not None:
            out.print(f"  Foxglove: ws://127.0.0.1:{bridge.port} (plan service, /goal topic)")
        if record is not None:
            out.print(f"  recording: {record}")
    for s in services.values():
        floors = f": {', '.join(str(f) for f in s.floors)}" if s.kind == "building" else ""
        out.print(f"  {s.name:<20} {s.kind}{floors}, version {s.version}")
    app = create_app(services, token=token, page=page_folder())
    scheme_host = f"[{host}]" if ":" in host else host
    out.print(f"serving {len(services)} map(s) on http://{scheme_host}:{port}/ "
              f"({'token required' if token else 'no token: this machine only'}); Ctrl-C stops")
    # the maps' ~10^5 Python objects live as long as the process: out of the cyclic collector's
    # sight, a full collection no longer stalls every request behind it (~20 ms on the clinic)
    gc.collect()
    gc.freeze()
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False, lifespan="off",
                            proxy_headers=False, loop="auto", http="auto", ws="auto")
    try:
        uvicorn.Server(config).run()
    finally:
        if bridge is not None:
            bridge.close()
        for s in services.values():
            s.close()
