"""The viser server of a studio (the simulator's and the ROS one) and its safety rails.

* :func:`create_server` binds where it is told (the studios default to loopback), refuses
  foreign origins and non-loopback ``Host`` headers (:func:`origin_guard`,
  :func:`request_allowed`), disables the share tunnel and keeps viser's banner quiet;
* :func:`install_upload_cap` refuses an oversized upload as soon as its size is announced;
* :func:`run_until_signal` runs a studio from the command line until Ctrl-C / SIGTERM.
"""

from __future__ import annotations

import contextlib
import errno
import io
import ipaddress
import logging
import re
import signal
import socket
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol
from urllib.parse import urlsplit

import viser
import websockets.asyncio.server

log = logging.getLogger(__name__)

_LOOPBACK_ORIGIN = re.compile(r"https?://(localhost|127\.0\.0\.1|\[::1\])(:\d+)?")
_LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


# ============================================================================================
# origin guard


def is_loopback(host: str) -> bool:
    h = host.strip("[]")
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def _split_host(value: str) -> str:
    """Host part of a ``Host`` header or an origin's netloc (lower case, no port/brackets)."""
    v = value.strip().lower()
    if v.startswith("["):
        return v[1 : v.find("]")] if "]" in v else v
    return v.rsplit(":", 1)[0] if v.count(":") == 1 else v


def request_allowed(origin: str | None, host_header: str | None, bind_host: str) -> bool:
    """Whether a request may reach the studio.

    Loopback binding (the default): the ``Host`` header must name a loopback host (defeats DNS
    rebinding) and a browser's ``Origin`` must be a loopback page (defeats cross-site
    websocket hijacking). Other bindings (explicit LAN use): the ``Origin``, when present,
    must be the page's own origin (same host and port as ``Host``).
    """
    host = _split_host(host_header or "")
    if is_loopback(bind_host):
        if host not in _LOOPBACK_HOSTS:
            return False
        return origin is None or _LOOPBACK_ORIGIN.fullmatch(origin.strip().lower()) is not None
    if origin is None:
        return True
    try:
        netloc = urlsplit(origin.strip()).netloc.lower()
    except ValueError:
        return False
    return bool(netloc) and netloc == (host_header or "").strip().lower()


_serve_lock = threading.Lock()


class PageHandler(Protocol):
    """Answers the HTTP requests it owns, else passes them to viser's handler ``inner``
    (:class:`studio.poster.PosterPage`)."""

    def respond(
        self, connection: Any, request: Any, inner: Callable[[Any, Any], Any] | None
    ) -> Any: ...


@contextlib.contextmanager
def origin_guard(bind_host: str, page: PageHandler | None = None) -> Iterator[None]:
    """While viser builds its server, wrap ``websockets.asyncio.server.serve`` so every HTTP
    and websocket request passes :func:`request_allowed` (403 otherwise); an allowed request
    goes to ``page`` when given (which passes what it does not own on to viser)."""
    original = websockets.asyncio.server.serve

    def guarded_serve(handler: Any, *args: Any, **kwargs: Any) -> Any:
        inner = kwargs.get("process_request")

        def process_request(connection: Any, request: Any) -> Any:
            origins = request.headers.get_all("Origin")
            hosts = request.headers.get_all("Host")
            # a repeated Origin or Host header is ambiguous: refused (never a 500)
            allowed = (
                len(origins) <= 1
                and len(hosts) == 1
                and request_allowed(origins[0] if origins else None, hosts[0], bind_host)
            )
            if not allowed:
                log.warning("refused request from origin %r (Host %r)", origins, hosts)
                return connection.respond(403, "Forbidden: foreign origin\n")
            if page is not None:
                return page.respond(connection, request, inner)
            return inner(connection, request) if inner is not None else None

        kwargs["process_request"] = process_request
        if is_loopback(bind_host):
            kwargs["origins"] = [None, _LOOPBACK_ORIGIN]
        return original(handler, *args, **kwargs)

    with _serve_lock:
        websockets.asyncio.server.serve = guarded_serve  # type: ignore[misc,assignment]
        try:
            yield
        finally:
            websockets.asyncio.server.serve = original  # type: ignore[misc]


# ============================================================================================
# the server


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Swallow viser's banner / "Server stopped" prints (the studio prints its own line)."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def check_port(port: object) -> int:
    """``port`` as a TCP port number (0 = any free port); ValueError otherwise."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer from 0 to 65535, got {port!r}")
    return port


def probe_bind(host: str, port: int) -> None:
    """Bind ``host``:``port`` once (as the server will, SO_REUSEADDR) and let go, so a port in
    use or an address that is not this machine's fails here with one clear OSError (viser
    would silently move to the next port, or retry 1000 ports and hang)."""
    try:
        infos = socket.getaddrinfo(
            host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )
    except socket.gaierror as exc:
        raise OSError(f"cannot resolve host {host!r}: {exc.strerror or exc}") from None
    for family, kind, proto, _name, addr in infos:
        with socket.socket(family, kind, proto) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind(addr)
            except OSError as exc:
                what = exc.strerror or str(exc)
                if exc.errno == errno.EADDRINUSE:
                    raise OSError(
                        f"port {port} on {host} is already in use (choose another with "
                        "--port, or --port 0 for any free port)"
                    ) from None
                raise OSError(f"cannot listen on {host}:{port}: {what}") from None


def create_server(
    host: str, port: int, *, label: str, page: PageHandler | None = None
) -> viser.ViserServer:
    """The viser server of a studio (simulator or ROS): foreign origins refused
    (:func:`origin_guard`), no share link, the studio's theme, no shadows, no environment map;
    ``page`` answers the HTTP requests it owns (the simulator studio's poster,
    :mod:`studio.poster`).

    Raises ValueError for a port outside 0..65535 and OSError when ``host``:``port`` cannot
    be bound (a busy port is refused, never replaced by another one)."""
    port = check_port(port)
    probe_bind(host, port)
    with origin_guard(host, page), _quiet_stdout():
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # taken between the probe and the bind
        got = server.get_port()
        stop_server(server)
        raise OSError(f"port {port} on {host} is already in use (the server got {got})")
    try:
        server.request_share_url = lambda *a, **k: None  # type: ignore[method-assign]
        server.gui.configure_theme(
            show_share_button=False, control_width="large", brand_color=(25, 100, 255)
        )
        server.gui.set_panel_label(label)
        # a flat top-down view needs no shadows (and software WebGL is much faster without)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        # no environment map: viser's client keeps the canvas at 5 % opacity until its HDR
        # map is decoded and prefiltered, then fades it in over 5 frames -- seconds in
        # software WebGL, while the map is already there (studio.bench: first picture). The
        # default lights alone light the robot and markers of a top-down view.
        server.scene.configure_environment_map(None)
    except BaseException:
        stop_server(server)
        raise
    return server


def stop_server(server: viser.ViserServer) -> None:
    """Stop a studio's server without viser's "Server stopped" print."""
    with _quiet_stdout():
        server.stop()


def server_url(host: str, port: int) -> str:
    """The URL a browser on this machine opens for a server bound to ``host``:``port``."""
    h = host
    if h in ("0.0.0.0", "", "::"):
        h = "127.0.0.1"
    if ":" in h:
        h = f"[{h}]"
    return f"http://{h}:{port}"


def end_upload_in_browser(client: Any, start: Any) -> None:
    """Tell the browser that started the upload ``start`` (a FileTransferStartUpload) that it
    is over: without it the refused upload's "Uploading..." spinner stays and the upload
    button stays disabled until the page is reloaded. The transfer is acknowledged as
    complete (the button comes back) and its progress notification removed (the studio's
    "Upload refused" notification says what happened). Only that client is told."""
    conn = getattr(client, "_websock_connection", None)  # internal (viser 1.1)
    if conn is None:
        return
    try:
        from viser import _messages

        size = int(start.size_bytes)
        conn.queue_message(
            _messages.FileTransferPartAck(
                source_component_uuid=start.source_component_uuid,
                transfer_uuid=start.transfer_uuid,
                transferred_bytes=size,
                total_bytes=size,
            )
        )
        conn.queue_message(_messages.RemoveNotificationMessage("upload-" + start.transfer_uuid))
    except (AttributeError, TypeError) as exc:
        log.warning("viser internals changed: the refused upload's spinner stays (%s)", exc)


def install_upload_cap(
    server: viser.ViserServer,
    limit: Callable[[], int],
    refused: Callable[[Any, str, int, int], None],
) -> None:
    """Refuse an upload larger than ``limit()`` bytes as soon as its size is announced
    (viser itself buffers any size): ``refused(client, filename, size, limit)`` reports it.
    The upload callbacks check the size again."""
    try:
        from viser import _messages

        states = server.gui._current_file_upload_states  # internal (viser 1.1)
        ws = server._websock_server  # internal (viser 1.1)
    except AttributeError:
        log.warning("viser internals changed: upload size is checked after the upload only")
        return

    def on_start(client_id: Any, message: Any) -> None:
        cap = limit()
        if message.size_bytes <= cap:
            return
        states.pop(message.transfer_uuid, None)
        client = server.get_clients().get(client_id)
        end_upload_in_browser(client, message)
        refused(client, str(message.filename), int(message.size_bytes), cap)

    ws.register_handler(_messages.FileTransferStartUpload, on_start)


# ============================================================================================
# command line


class Servable(Protocol):
    """What :func:`run_until_signal` runs: a studio that starts and stops."""

    def start(self) -> object: ...

    def stop(self) -> None: ...


Banner = Callable[[], Iterable[str]] | Iterable[str]


def run_until_signal(
    studio: Servable,
    *,
    host: str,
    banner: Banner,
    on_stop: Callable[[], object] | None = None,
) -> int:
    """Start ``studio``, print the banner, block until Ctrl-C / SIGTERM, stop it cleanly.

    Shared by the simulator studio and the ROS studio. ``banner`` is the lines to print
    once the studio runs, or a function returning them (called after ``studio.start()``, so
    the lines can name the port actually bound). Returns 0, or 2 if the server cannot start.
    ``on_stop`` runs after ``studio.stop()``; the studio is stopped whatever happens after it
    started (a failing banner included).
    """
    try:
        studio.start()
    except (OSError, ValueError) as exc:
        print(f"error: cannot start the studio server: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = threading.Event()
    previous: Any = None
    in_main = threading.current_thread() is threading.main_thread()
    try:
        if in_main:
            previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
        if not is_loopback(host):
            print(
                f"warning: listening on {host}: anyone who can reach this address can use the "
                "studio",
                file=sys.stderr,
                flush=True,
            )
        for line in banner() if callable(banner) else banner:
            print(line, flush=True)
        while not stop.wait(0.25):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        studio.stop()
        if on_stop is not None:
            on_stop()
        if in_main and previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0
