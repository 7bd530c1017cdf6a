"""viser's own port admits our proxy only: a per-run secret header, checked at its handshake.

viser listens on 127.0.0.1 at a port of its own, which any page the user visits
could open a websocket to (browsers allow websockets to any address, and a port
can be scanned) and then use viser's GUI (its Undo, its sliders). The proxy
(app.server.routers.viser_proxy) adds ``X-Robot-Builder-Proxy: SECRET`` to the
websocket it opens; :func:`admit_only_proxy` makes viser close, before it reads a
single message, every connection without that secret or with an ``Origin``
header (a browser's). viser offers no handshake hook, so the check runs as the
first of its connect callbacks, when the connection is registered but its
reader and writers have not started: the refused connection's ``recv`` is
replaced by one that reports it closed (messages it queued are never read),
then it is closed with 1008.
"""

from __future__ import annotations

import hmac
import secrets

import viser
from websockets.exceptions import ConnectionClosedError
from websockets.frames import Close

#: The header the proxy adds to every websocket it opens to viser.
HEADER = "X-Robot-Builder-Proxy"
#: Close code and reason sent to a refused connection.
REFUSED = Close(1008, "only the builder's own address may open the 3D view")


def new_secret() -> str:
    return secrets.token_urlsafe(32)


def admit_only_proxy(server: viser.ViserServer, secret: str) -> None:
    """Refuse, on ``server``'s port, every websocket that does not carry ``secret``."""
    infra = server._websock_server  # viser has no public handshake hook

    async def gate(client) -> None:  # viser.infra.WebsockClientConnection
        connection = infra._live_connections.get(client.client_id)
        if connection is None:
            return
        headers = connection.request.headers if connection.request is not None else {}
        given = headers.get(HEADER, "")
        if "Origin" not in headers and hmac.compare_digest(given, secret):
            return

        async def closed(*_args, **_kwargs):
            raise ConnectionClosedError(None, REFUSED)

        # nothing this client sent is ever handled (a method replaced on this one connection)
        connection.recv = closed  # type: ignore[method-assign]
        await connection.close(REFUSED.code, REFUSED.reason)

    infra._client_connect_cb.insert(0, gate)
