"""Who may talk to the builder: ASGI middleware checking Host, Origin and the access token.

The builder runs on the user's own machine and writes files there, so any web
page the user visits may try to reach it. Three checks, before any route runs:

- **Host allow-list** (DNS rebinding: a hostile name made to resolve to
  127.0.0.1). The Host header's name must be one this server answers to: the
  bound address, ``127.0.0.1``, ``localhost``, ``::1`` (and, bound to every
  interface, this machine's own names and addresses), plus ``--allow-host``.
  Anything else gets 421 and a sentence; a websocket is refused (403).
- **Origin** (cross-site requests, cross-site websocket hijacking). Every
  state-changing request (not GET, HEAD or OPTIONS) and every websocket is
  refused with 403 when it carries an ``Origin`` other than the server's own
  address, or ``Sec-Fetch-Site: cross-site``. Clients without those headers
  (scripts, curl, the test client) pass: browsers always send them.
- **Access token** (only when bound to a non-loopback address): every request
  needs the token, given once in the address (``?token=...``, as Jupyter does;
  answered by a redirect that stores it in an HttpOnly, SameSite=Strict cookie),
  then by the cookie, or as ``Authorization: Bearer TOKEN``. Otherwise 403.

Refusals answer ``{"detail": sentence}``. docs/security.md says what this defends.
"""

from __future__ import annotations

import contextlib
import hmac
import ipaddress
import json
import secrets
import socket
from collections.abc import Iterable
from http.cookies import SimpleCookie
from urllib.parse import parse_qsl, urlencode, urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

#: Names every server answers to.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
#: Methods that must not change anything (so carry no Origin check).
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
COOKIE = "robot_builder_token"
TOKEN_PARAM = "token"


def is_loopback(host: str) -> bool:
    """True for an address only this machine can reach (127.0.0.0/8, ::1, localhost)."""
    name = host.strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def is_wildcard(host: str) -> bool:
    """True for an address that binds every interface (0.0.0.0, ::, empty)."""
    return host.strip("[]") in {"", "0.0.0.0", "::"}


def allowed_hosts(bound: str, extra: Iterable[str] = ()) -> frozenset[str]:
    """The Host names a server bound to ``bound`` answers to (lower case, no port)."""
    names = {*LOOPBACK_NAMES, bound.strip("[]").lower(), *(h.strip("[]").lower() for h in extra)}
    if is_wildcard(bound):
        names |= _own_names()
    names.discard("")
    return frozenset(names)


def _own_names() -> set[str]:
    """This machine's host names and the addresses they resolve to."""
    names = {socket.gethostname().lower(), socket.getfqdn().lower()}
    for name in list(names):
        with contextlib.suppress(OSError):
            names |= {str(info[4][0]).lower() for info in socket.getaddrinfo(name, None)}
    return names


def host_name(host_header: str) -> str:
    """The name of a Host header without its port: ``[::1]:80`` -> ``::1``."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1 : h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


def other_loopback(host_header: str) -> str | None:
    """The same server under its other loopback name, as a Host header: ``127.0.0.1:8000``
    -> ``localhost:8000`` and back; None for any other name. The page frames the 3D view
    from there: another site, so that Chromium gives it a process of its own
    (docs/builder.md, "The 3D view in a process of its own")."""
    name = host_name(host_header)
    other = {"127.0.0.1": "localhost", "localhost": "127.0.0.1"}.get(name)
    if other is None:
        return None
    port = host_header.strip().rsplit(":", 1)[1] if host_header.count(":") == 1 else ""
    return f"{other}:{port}" if port else other


def same_token(given: str, token: str) -> bool:
    """Whether ``given`` is ``token``, in constant time; any text compares (a non-ASCII
    one, from a query or a Latin-1 header, is simply not the token: 403, not 500)."""
    return hmac.compare_digest(given.encode("utf-8", "surrogateescape"), token.encode("utf-8"))


def new_token() -> str:
    """A fresh access token (256 random bits, URL-safe)."""
    return secrets.token_urlsafe(32)


class Guard:
    """ASGI middleware: the Host allow-list, the Origin check and (optionally) the token.

    ``hosts``: the allowed Host names (see :func:`allowed_hosts`); ``token``:
    required on every request when not None.
    """

    def __init__(self, app: ASGIApp, *, hosts: Iterable[str], token: str | None = None) -> None:
        self.app = app
        self.hosts = frozenset(h.lower() for h in hosts)
        self.token = token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope["headers"]}
        refusal = self._refusal(scope, headers)
        if refusal is None and self.token is not None:
            checked = await self._check_token(scope, headers, send)
            if isinstance(checked, str):  # "": answered (the token was in the address: a redirect)
                return None
            refusal = checked
        if refusal is None:
            return await self.app(scope, receive, send)
        status, sentence = refusal
        if scope["type"] == "websocket":
            return await _deny_websocket(receive, send, status, sentence)
        return await _answer(send, status, sentence)

    def _refusal(self, scope: Scope, headers: dict[str, str]) -> tuple[int, str] | None:
        host = headers.get("host", "")
        name = host_name(host)
        if name not in self.hosts:
            return 421, (
                f"this server does not answer to the host {host!r}; open it at 127.0.0.1 "
                f"or localhost, or start it with --allow-host {name or 'NAME'}"
            )
        changing = scope["type"] == "websocket" or scope["method"] not in SAFE_METHODS
        if not changing:
            return None
        origin = headers.get("origin")
        if origin is not None and urlsplit(origin).netloc.lower() != host.lower():
            return 403, f"a request from another site ({origin[:100]}) is refused"
        if headers.get("sec-fetch-site", "").lower() == "cross-site":
            return 403, "a request from another site is refused"
        return None

    async def _check_token(
        self, scope: Scope, headers: dict[str, str], send: Send
    ) -> tuple[int, str] | str | None:
        assert self.token is not None
        query = dict(parse_qsl(scope.get("query_string", b"").decode("latin-1")))
        given = query.get(TOKEN_PARAM)
        if given is not None and same_token(given, self.token):
            if scope["type"] == "http" and scope["method"] in ("GET", "HEAD"):
                await self._redirect_with_cookie(scope, query, send)
                return ""
            return None
        cookie = SimpleCookie()
        try:
            cookie.load(headers.get("cookie", ""))
        except Exception:  # a malformed Cookie header is just no cookie
            cookie = SimpleCookie()
        if COOKIE in cookie and same_token(cookie[COOKIE].value, self.token):
            return None
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer ") and same_token(auth[7:].strip(), self.token):
            return None
        return 403, ("this builder needs its access token: open the address it printed "
                     "(ending in ?token=...)")

    async def _redirect_with_cookie(self, scope: Scope, query: dict, send: Send) -> None:
        """303 to the same address without the token, storing it in a cookie."""
        rest = urlencode({k: v for k, v in query.items() if k != TOKEN_PARAM})
        location = scope.get("path", "/") + (f"?{rest}" if rest else "")
        cookie = f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict"
        await send({"type": "http.response.start", "status": 303, "headers": [
            (b"location", location.encode("latin-1", "replace")),
            (b"set-cookie", cookie.encode("latin-1")),
            (b"content-length", b"0"),
        ]})
        await send({"type": "http.response.body", "body": b""})


async def _answer(send: Send, status: int, sentence: str) -> None:
    body = json.dumps({"detail": sentence}).encode()
    await send({"type": "http.response.start", "status": status, "headers": [
        (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
    ]})
    await send({"type": "http.response.body", "body": body})


async def _deny_websocket(receive: Receive, send: Send, status: int, sentence: str) -> None:
    """Refuse a websocket handshake: closing before accepting makes uvicorn answer 403;
    the sentence goes in the close reason (what a test client sees)."""
    event = await receive()
    if event["type"] != "websocket.connect":
        return
    await send({"type": "websocket.close", "code": 1008, "reason": sentence[:120]})
