"""A small HTTP server on 127.0.0.1 over :class:`cuetune.tuner.session.TunerSession`.

Python's standard ``ThreadingHTTPServer``: no dependency, no event loop, one request costs a
thread switch; the time of an update is the assessment's, not the server's. Routes:

* ``GET /``: the page (``static/index.html``); ``GET /static/<file>``: its script, styles and
  the vendored uPlot;
* ``GET /api/session``: records, controls and their bounds, platform joints, Sinacori regions;
* ``GET /api/mts``: the current MTS (the MTS file's structure as JSON);
* ``POST /api/assess`` ``{"mts": {...}, "view": {"record": 0}}``: metrics, plus signals with
  ``view``;
* ``POST /api/mts/toml`` ``{"mts": {...}}`` → ``{"toml": "..."}`` (what *save* writes);
  ``POST /api/mts/parse`` ``{"toml": "...", "name": "file.toml"}`` → ``{"mts": {...}}``;
* ``POST /api/optimise`` ``{"mts": {...}, "budget": 2000, ...}`` starts the optimiser,
  ``GET /api/optimise`` reports its progress and result, ``POST /api/optimise/cancel`` stops it.

Errors in the input answer 4xx with ``{"error": "field: one line"}``, never 500. What a web
page elsewhere could send is refused before any work is done:

* a ``Host`` that is not this loopback address (403): no DNS rebinding;
* an ``Origin`` (or, when there is none, a ``Referer``) that is not the served origin
  ``http://127.0.0.1:PORT``, or ``Sec-Fetch-Site: cross-site``/``same-site`` (403), on every
  request; a POST must carry one of the two (browsers always send ``Origin`` on POST);
* a POST without ``Content-Type: application/json`` (415): a cross-site form or ``text/plain``
  fetch cannot reach the API without a CORS preflight, which this server never grants;
* a POST without the session's random token in the ``X-Cuetune-Token`` header (403). The token
  is written into the page (``<meta name="cuetune-token">``) when it is served; another site
  cannot read the page (same-origin policy), so it cannot learn the token;
* a POST whose ``Content-Length`` is missing, not a whole number or negative (400) or above
  :data:`MAX_BODY` (413), answered before a byte of the body is read; a client that stops
  sending for :data:`READ_TIMEOUT_S` is answered 408 and dropped.
"""

from __future__ import annotations

import hmac
import json
import secrets
import sys
import threading
import traceback
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

from ..errors import CuetuneError
from ..optimise import METHODS
from .session import TunerSession, mts_from_json, mts_from_toml, mts_to_json

STATIC_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                ".css": "text/css; charset=utf-8", ".txt": "text/plain; charset=utf-8",
                ".LICENSE": "text/plain; charset=utf-8"}
#: the page may load nothing from anywhere but this server
CSP = ("default-src 'self'; script-src 'self'; connect-src 'self'; img-src 'self' data: blob:; "
       "style-src 'self' 'unsafe-inline'; object-src 'none'; base-uri 'none'; "
       "form-action 'none'; frame-ancestors 'none'")
MAX_BODY = 8 * 1024 * 1024
#: seconds the server waits for the next bytes of a request before dropping the client
READ_TIMEOUT_S = 10.0
#: the header in which the page sends the session token with every POST
TOKEN_HEADER = "X-Cuetune-Token"
#: where the served page receives the token (``index.html`` holds this placeholder)
TOKEN_PLACEHOLDER = b"__CUETUNE_TOKEN__"
#: JSON nesting deeper than this is refused (the API's objects are 4 levels deep)
MAX_DEPTH = 32


class ClientError(CuetuneError):
    """A request the server refuses, with its HTTP status (4xx)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = int(status)


def _no_constant(name: str) -> float:
    raise CuetuneError(f"request body: {name} is not JSON (give a finite number)")


def _depth(x: Any, limit: int = MAX_DEPTH) -> int:
    """Nesting depth of decoded JSON, stopping once past ``limit``."""
    stack, deepest = [(x, 1)], 0
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict | list):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return deepest


def parse_body(raw: bytes) -> dict[str, Any]:
    """The request body as a JSON object; anything else raises :class:`CuetuneError`.

    ``Infinity``, ``-Infinity`` and ``NaN`` (Python's JSON extensions) are refused; nesting
    deeper than :data:`MAX_DEPTH` is refused (the parser's own recursion limit included).
    """
    try:
        data = json.loads(raw or b"{}", parse_constant=_no_constant)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CuetuneError(f"request body is not JSON ({exc})") from None
    except RecursionError:
        raise CuetuneError(f"request body: nested deeper than {MAX_DEPTH} levels") from None
    if not isinstance(data, dict):
        raise CuetuneError("request body must be a JSON object")
    if _depth(data) > MAX_DEPTH:
        raise CuetuneError(f"request body: nested deeper than {MAX_DEPTH} levels")
    return data


def _static(name: str) -> bytes | None:
    base = resources.files("cuetune") / "tuner" / "static"
    if "/" in name or "\\" in name or name.startswith("."):
        return None
    f = base / name
    return f.read_bytes() if f.is_file() else None


class _Handler(BaseHTTPRequestHandler):
    server: TunerServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (stdlib signature)
        if self.server.verbose:
            super().log_message(format, *args)

    # ----- plumbing -------------------------------------------------------------------------
    def setup(self) -> None:
        self.timeout = self.server.read_timeout_s  # socket timeout for every read
        super().setup()

    def _host(self) -> str | None:
        """The validated ``Host`` (``127.0.0.1:PORT`` or ``localhost:PORT``), else ``None``."""
        host = (self.headers.get("Host") or "").strip().lower()
        port = self.server.server_address[1]
        return host if host in {f"127.0.0.1:{port}", f"localhost:{port}"} else None

    def _check_origin(self, host: str, method: str) -> None:
        """Refuse (403) a request another site's page made; see the module docstring."""
        served = f"http://{host}"
        site = (self.headers.get("Sec-Fetch-Site") or "").strip().lower()
        if site in ("cross-site", "same-site"):
            raise ClientError(HTTPStatus.FORBIDDEN, f"Sec-Fetch-Site: {site}: the tuner "
                              f"answers only its own page ({served})")
        origin = self.headers.get("Origin")
        referer = self.headers.get("Referer")
        if origin is not None:
            if origin.strip().lower().rstrip("/") != served:
                raise ClientError(HTTPStatus.FORBIDDEN, f"Origin {origin!r}: the tuner answers "
                                  f"only its own page ({served})")
        elif referer is not None:
            r = referer.strip().lower()
            if not (r == served or r.startswith(served + "/")):
                raise ClientError(HTTPStatus.FORBIDDEN, f"Referer {referer!r}: the tuner "
                                  f"answers only its own page ({served})")
        elif method != "GET":
            raise ClientError(HTTPStatus.FORBIDDEN, f"Origin: missing; a POST must come from "
                              f"the tuner's page ({served}) or give Origin: {served}")

    def _check_post(self) -> None:
        """Content type and session token of a state-changing request."""
        ctype = (self.headers.get("Content-Type") or "").split(";", 1)[0].strip().lower()
        if ctype != "application/json":
            raise ClientError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                              f"Content-Type {ctype or 'missing'!r}: send application/json")
        token = self.headers.get(TOKEN_HEADER) or ""
        if not hmac.compare_digest(token.encode(), self.server.token.encode()):
            raise ClientError(HTTPStatus.FORBIDDEN, f"{TOKEN_HEADER}: missing or wrong; "
                              "reload the tuner's page")

    def _content_length(self) -> int:
        """The announced body size, checked before a byte of it is read."""
        if self.headers.get("Transfer-Encoding"):
            raise ClientError(HTTPStatus.BAD_REQUEST, "Transfer-Encoding: not supported; "
                              "send a Content-Length")
        text = self.headers.get("Content-Length")
        if text is None:
            raise ClientError(HTTPStatus.BAD_REQUEST, "Content-Length: missing")
        text = text.strip()
        if not text.isdigit():
            raise ClientError(HTTPStatus.BAD_REQUEST,
                              f"Content-Length {text!r}: not a whole number of bytes >= 0")
        n = int(text)
        if n > MAX_BODY:
            raise ClientError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                              f"Content-Length {n}: the body may be at most {MAX_BODY} bytes")
        return n

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("Content-Security-Policy", CSP)
        self.send_header("X-Content-Type-Options", "nosniff")
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, data: Any) -> None:
        body = json.dumps(data, allow_nan=False, separators=(",", ":")).encode()
        self._send(status, body, "application/json")

    def _body(self) -> dict[str, Any]:
        n = self._content_length()
        try:
            raw = self.rfile.read(n) if n else b""
        except TimeoutError:
            raise ClientError(HTTPStatus.REQUEST_TIMEOUT, f"request body: nothing received "
                              f"for {self.server.read_timeout_s:g} s") from None
        if len(raw) < n:
            raise ClientError(HTTPStatus.BAD_REQUEST, f"request body: {len(raw)} of the "
                              f"{n} bytes announced by Content-Length")
        return parse_body(raw)

    def _dispatch(self, method: str) -> None:
        host = self._host()
        if host is None:
            self.close_connection = True
            self._json(HTTPStatus.FORBIDDEN, {"error": "the tuner answers only on 127.0.0.1"})
            return
        path = self.path.split("?", 1)[0]
        try:
            self._check_origin(host, method)
            if method == "GET":
                self._get(path)
            else:
                self._check_post()
                self._post(path, self._body())
        except ClientError as exc:
            self.close_connection = True  # the body may be unread: the stream is out of step
            self._json(exc.status, {"error": str(exc)})
        except CuetuneError as exc:
            self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
        except Exception as exc:  # a bug of the server: report it on the page, keep serving
            traceback.print_exc()
            self._json(HTTPStatus.INTERNAL_SERVER_ERROR,
                       {"error": f"internal error: {type(exc).__name__}: {exc}"})

    def do_GET(self) -> None:  # noqa: N802 (stdlib name)
        self._dispatch("GET")

    def do_POST(self) -> None:  # noqa: N802 (stdlib name)
        self._dispatch("POST")

    # ----- routes ---------------------------------------------------------------------------
    def _get(self, path: str) -> None:
        s = self.server.session
        if path in ("/", "/index.html"):
            page = (_static("index.html") or b"").replace(TOKEN_PLACEHOLDER,
                                                          self.server.token.encode())
            self._send(HTTPStatus.OK, page, STATIC_TYPES[".html"])
        elif path.startswith("/static/"):
            name = path.removeprefix("/static/")
            body = _static(name)
            ext = "." + name.rsplit(".", 1)[-1] if "." in name else ""
            if body is None or ext not in STATIC_TYPES:
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no such file: {name}"})
            else:
                self._send(HTTPStatus.OK, body, STATIC_TYPES[ext])
        elif path == "/api/session":
            self._json(HTTPStatus.OK, s.info())
        elif path == "/api/mts":
            self._json(HTTPStatus.OK, s.current_mts())
        elif path == "/api/optimise":
            self._json(HTTPStatus.OK, s.optimise_status())
        elif path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
        else:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such route: GET {path}"})

    def _post(self, path: str, data: dict[str, Any]) -> None:
        s = self.server.session
        if path == "/api/assess":
            view = data.get("view")
            if view is not None and not isinstance(view, dict):
                raise CuetuneError('view: expected {"record": INDEX, "points": N}')
            self._json(HTTPStatus.OK, s.assess_all(mts_from_json(data.get("mts")), view=view))
        elif path == "/api/mts/toml":
            self._json(HTTPStatus.OK, {"toml": mts_from_json(data.get("mts")).to_toml()})
        elif path == "/api/mts/parse":
            text = data.get("toml")
            if not isinstance(text, str):
                raise CuetuneError('toml: expected {"toml": "<MTS TOML text>"}')
            if "\x00" in text:
                raise CuetuneError("toml: holds a NUL character; give the MTS file's text")
            mts = mts_from_toml(text, _file_name(data.get("name")))
            self._json(HTTPStatus.OK, {"mts": mts_to_json(mts)})
        elif path == "/api/optimise":
            opts = _optimise_options(data)
            self._json(HTTPStatus.OK, s.start_optimise(mts_from_json(data.get("mts")), **opts))
        elif path == "/api/optimise/cancel":
            self._json(HTTPStatus.OK, s.cancel_optimise())
        else:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such route: POST {path}"})


def _file_name(name: Any) -> str:
    """The name a loaded MTS file had on the user's disk (only its last part is used)."""
    if name is None or name == "":
        return "loaded.toml"
    if not isinstance(name, str):
        raise CuetuneError(f"name: expected the file's name as text, got {type(name).__name__}")
    if any(ord(c) < 32 for c in name) or len(name) > 255:
        raise CuetuneError(f"name {name!r}: control characters or over 255 characters; "
                           "give the file's plain name")
    return name


#: the optional fields of ``POST /api/optimise``: JSON type and a check of the value
_OPTIMISE_FIELDS: dict[str, tuple[type | tuple[type, ...], Any, str]] = {
    "budget": (int, lambda v: v >= 1, "a whole number of evaluations >= 1"),
    "method": (str, lambda v: v in METHODS, f"one of {', '.join(METHODS)}"),
    "seed": (int, lambda v: 0 <= v < 2**32, "a whole number from 0 to 2**32 - 1"),
    "free": (str, lambda v: True, "text: all, or a comma-separated list of channels"),
    "margin": ((int, float), lambda v: 0.0 <= v < 1.0, "a number from 0 to below 1"),
    "robust": (str, lambda v: v in ("mean", "max"), "mean or max"),
}


def _optimise_options(data: dict[str, Any]) -> dict[str, Any]:
    """The optimiser options of a ``POST /api/optimise`` body, each checked by type and range."""
    opts: dict[str, Any] = {}
    for key, (kind, ok, what) in _OPTIMISE_FIELDS.items():
        if key not in data:
            continue
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, kind) or not ok(v):
            raise CuetuneError(f"{key} {v!r}: give {what}")
        opts[key] = v
    return opts


class TunerServer(ThreadingHTTPServer):
    """``ThreadingHTTPServer`` bound to 127.0.0.1 serving one :class:`TunerSession`."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, session: TunerSession, port: int = 0, verbose: bool = False,
                 read_timeout_s: float = READ_TIMEOUT_S) -> None:
        self.session = session
        self.verbose = verbose
        self.read_timeout_s = float(read_timeout_s)
        #: the per-session secret the page sends with every POST (see the module docstring)
        self.token = secrets.token_urlsafe(32)
        try:
            super().__init__(("127.0.0.1", int(port)), _Handler)
        except OSError as exc:
            raise CuetuneError(
                f"cannot listen on 127.0.0.1:{port} ({exc.strerror}); give another --port "
                "(0 picks a free one)") from None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/"

    def handle_error(self, request: Any, client_address: tuple[str, int]) -> None:
        """A client that hung up (a closed tab, a refused request's peer) is not a server fault.

        The standard server prints a traceback for it; only other errors keep that.
        """
        if isinstance(sys.exc_info()[1], (ConnectionResetError, BrokenPipeError)):
            if self.verbose:
                sys.stderr.write(f"tuner: {client_address[0]}:{client_address[1]} hung up\n")
            return
        super().handle_error(request, client_address)

    def start_background(self) -> threading.Thread:
        """Serve in a daemon thread (tests, notebooks); stop with :meth:`shutdown`."""
        th = threading.Thread(target=self.serve_forever, name="cuetune-tuner", daemon=True)
        th.start()
        return th
