"""The tuner refuses what a web page elsewhere, or a broken client, could send it.

Raw sockets and ``http.client`` on 127.0.0.1: a cross-site POST changes nothing, a body that is
not JSON is refused, a bad ``Content-Length`` is answered before the body is sent, a silent
client is dropped, and client mistakes are 4xx naming the field, never 500.
"""

from __future__ import annotations

import http.client
import json
import socket

import pytest
from tuner_helpers import page_token, write_records

from cuetune.platform import load_platform
from cuetune.records import load_record
from cuetune.tuner import TunerServer, TunerSession
from cuetune.tuner.server import MAX_BODY, TOKEN_HEADER
from cuetune.tuning import load_mts

START = "heliflight-r-baseline"


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tuner-sec")
    paths = write_records(folder, n=1, duration_s=12.0, rate_hz=25.0)
    session = TunerSession([load_record(paths[0])], load_mts(START), load_platform("heliflight-r"))
    server = TunerServer(session, port=0, read_timeout_s=1.0)
    server.start_background()
    port = server.server_address[1]
    yield {"session": session, "port": port, "origin": f"http://127.0.0.1:{port}",
           "token": page_token(server.url), "server": server}
    server.shutdown()
    server.server_close()


def request(srv, method: str, path: str, body: bytes | None = None,
            headers: dict[str, str] | None = None) -> tuple[int, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", srv["port"], timeout=30)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        return r.status, json.loads(r.read() or b"{}")
    finally:
        conn.close()


def good_headers(srv, **extra: str) -> dict[str, str]:
    return {"Content-Type": "application/json", "Origin": srv["origin"],
            TOKEN_HEADER: srv["token"], **extra}


def edited_mts() -> dict:
    mts = load_mts(START).with_tuned({"surge.k": 0.5}, name="evil")
    return json.loads(json.dumps(mts.model_dump(mode="json")))


def current_name(srv) -> str:
    st, mts = request(srv, "GET", "/api/mts")
    assert st == 200
    return mts["name"]


def test_a_well_formed_same_origin_post_is_served(srv):
    body = json.dumps({"mts": edited_mts()}).encode()
    st, res = request(srv, "POST", "/api/mts/toml", body, good_headers(srv))
    assert st == 200, res
    assert 'name = "evil"' in res["toml"]


@pytest.mark.parametrize("change", [
    {"Origin": "http://evil.example"},                       # another site
    {"Origin": "null"},                                      # a sandboxed frame or a file
    {"Origin": None, "Referer": "http://evil.example/page"},  # no Origin: the Referer decides
    {"Origin": None},                                        # neither: not from the page
    {TOKEN_HEADER: None},                                    # the page's token missing
    {TOKEN_HEADER: "0" * 43},                                # a guessed token
])
def test_a_cross_site_post_is_refused_and_changes_nothing(srv, change):
    before = current_name(srv)
    headers = good_headers(srv)
    for k, v in change.items():
        if v is None:
            headers.pop(k)
        else:
            headers[k] = v
    body = json.dumps({"mts": edited_mts()}).encode()
    st, res = request(srv, "POST", "/api/assess", body, headers)
    assert st == 403, res
    assert "error" in res
    assert current_name(srv) == before == START
    # nor can it start an optimisation
    st, _ = request(srv, "POST", "/api/optimise",
                    json.dumps({"mts": edited_mts(), "budget": 10**8}).encode(), headers)
    assert st == 403
    assert request(srv, "GET", "/api/optimise")[1]["state"] == "idle"


def test_a_text_plain_post_is_refused(srv):
    body = json.dumps({"mts": edited_mts()}).encode()
    st, res = request(srv, "POST", "/api/assess", body,
                      good_headers(srv, **{"Content-Type": "text/plain"}))
    assert st == 415, res
    assert "application/json" in res["error"]
    assert current_name(srv) == START


def test_a_cross_site_read_is_refused(srv):
    st, res = request(srv, "GET", "/api/session", headers={"Origin": "http://evil.example"})
    assert st == 403
    st, res = request(srv, "GET", "/api/session", headers={"Sec-Fetch-Site": "cross-site"})
    assert st == 403
    # a navigation typed by the user (no Origin) gets the page with a token in it
    st = request_raw_status(srv, "GET", "/", {"Sec-Fetch-Site": "none"})
    assert st == 200


def request_raw_status(srv, method, path, headers):
    conn = http.client.HTTPConnection("127.0.0.1", srv["port"], timeout=30)
    try:
        conn.request(method, path, headers=headers)
        return conn.getresponse().status
    finally:
        conn.close()


def raw_headers_then_read(srv, head: str, timeout_s: float = 10.0) -> tuple[int, bytes]:
    """Send only the request line and headers; read the answer without sending a body."""
    with socket.create_connection(("127.0.0.1", srv["port"]), timeout=timeout_s) as s:
        s.sendall(head.encode())
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    status = int(data.split(b" ", 2)[1]) if data else 0
    return status, data


def post_head(srv, length: str | None, ctype: str = "application/json") -> str:
    lines = ["POST /api/assess HTTP/1.1", f"Host: 127.0.0.1:{srv['port']}",
             f"Origin: {srv['origin']}", f"Content-Type: {ctype}",
             f"{TOKEN_HEADER}: {srv['token']}"]
    if length is not None:
        lines.append(f"Content-Length: {length}")
    return "\r\n".join(lines) + "\r\n\r\n"


@pytest.mark.parametrize("length,status", [("-1", 400), ("-100000000", 400), ("12x", 400),
                                           (None, 400), (str(MAX_BODY + 1), 413)])
def test_a_bad_content_length_is_answered_before_the_body(srv, length, status):
    # the body is never sent: an answer proves the server did not wait to read it
    st, data = raw_headers_then_read(srv, post_head(srv, length))
    assert st == status, data
    assert current_name(srv) == START


def test_a_silent_client_is_dropped(srv):
    # headers promise 100 bytes that never come: the read timeout (1 s here) answers 408
    st, data = raw_headers_then_read(srv, post_head(srv, "100"), timeout_s=20.0)
    assert st == 408, data


@pytest.mark.parametrize("raw,field", [
    (b'{"mts": {"translational": {"surge": {"k": Infinity}}}}', "Infinity"),
    (b'{"mts": NaN}', "NaN"),
    (b'{"a":' * 100_000 + b"1" + b"}" * 100_000, "nested"),
    (b'"just a string"', "object"),
    (b"\xff\xfe", "JSON"),
])
def test_a_malformed_json_body_is_400(srv, raw, field):
    st, res = request(srv, "POST", "/api/assess", raw, good_headers(srv))
    assert st == 400, res
    assert field in res["error"]


@pytest.mark.parametrize("path,body,field", [
    ("/api/mts/parse", {"toml": 'name = "x"', "name": "a\x00b.toml"}, "name"),
    ("/api/mts/parse", {"toml": 'name = "x"', "name": 5}, "name"),
    ("/api/mts/parse", {"toml": 7}, "toml"),
    ("/api/assess", {"mts": "baseline"}, "mts"),
    ("/api/assess", {"mts": None, "view": [1]}, "view"),
    ("/api/optimise", {"mts": None, "budget": "many"}, "budget"),
    ("/api/optimise", {"mts": None, "budget": True}, "budget"),
    ("/api/optimise", {"mts": None, "seed": 1.5}, "seed"),
    ("/api/optimise", {"mts": None, "margin": "wide"}, "margin"),
    ("/api/optimise", {"mts": None, "margin": 2.0}, "margin"),
    ("/api/optimise", {"mts": None, "free": ["roll"]}, "free"),
    ("/api/optimise", {"mts": None, "robust": "median"}, "robust"),
    ("/api/optimise", {"mts": None, "method": 3}, "method"),
])
def test_wrong_types_are_400_naming_the_field(srv, path, body, field):
    if body.get("mts", "") is None:
        body = {**body, "mts": json.loads(json.dumps(load_mts(START).model_dump(mode="json")))}
    st, res = request(srv, "POST", path, json.dumps(body).encode(), good_headers(srv))
    assert st == 400, res
    assert res["error"].startswith(field), res["error"]
    assert request(srv, "GET", "/api/optimise")[1]["state"] == "idle"


@pytest.mark.parametrize("exc,printed", [(ConnectionResetError(104, "reset by peer"), False),
                                         (BrokenPipeError(32, "broken pipe"), False),
                                         (ValueError("a server fault"), True)])
def test_a_client_hanging_up_prints_no_traceback_but_a_fault_does(srv, capsys, exc, printed):
    # the standard server prints a traceback for every exception in a handler; a peer that hung
    # up is the client's doing (a closed tab), a ValueError is ours and must stay loud
    try:
        raise exc
    except Exception:
        srv["server"].handle_error(None, ("127.0.0.1", 1))
    assert ("Traceback" in capsys.readouterr().err) is printed
