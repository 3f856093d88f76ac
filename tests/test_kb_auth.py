"""Credentials, TLS, redaction, and bad servers: small fake servers on loopback, and Fuseki."""

from __future__ import annotations

import json
import shutil
import socket
import ssl
import subprocess
import threading
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import quote

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.errors import KBError
from srp_kb.kb import KnowledgeBase
from srp_kb.kb.auth import credentials_for, redact, redact_url
from srp_kb.kb.server import free_port
from tests.fixtures_kb import Server

ASK_TRUE = json.dumps({"head": {}, "boolean": True}).encode()
COUNTS = json.dumps({"head": {"vars": ["objects", "observations", "tasks", "visits"]},
                     "results": {"bindings": []}}).encode()
SECRET = "s3cr3t-Pa55"
CREDS = ["SRP_SPARQL_USER", "SRP_SPARQL_PASSWORD", "SRP_SPARQL_TOKEN", "SRP_SPARQL_CA", "NETRC"]

Behaviour = Callable[[BaseHTTPRequestHandler], None]


class _Handler(BaseHTTPRequestHandler):
    behaviour: Behaviour
    seen: list[dict[str, str]]

    def do_POST(self) -> None:  # noqa: N802 - http.server's naming
        length = int(self.headers.get("Content-Length", 0))
        body = self.rfile.read(length).decode()
        self.seen.append({"path": self.path, "auth": self.headers.get("Authorization", ""), "body": body})
        type(self).behaviour(self)

    do_GET = do_POST  # noqa: N815

    def log_message(self, *args: object) -> None:
        return None


def _answer(code: int, ctype: str, body: bytes, headers: dict[str, str] | None = None) -> Behaviour:
    def run(h: BaseHTTPRequestHandler) -> None:
        h.send_response(code)
        h.send_header("Content-Type", ctype)
        h.send_header("Content-Length", str(len(body)))
        for k, v in (headers or {}).items():
            h.send_header(k, v)
        h.end_headers()
        h.wfile.write(body)
    return run


def _sparql_ok(h: BaseHTTPRequestHandler) -> None:
    body = h.seen[-1]["body"]  # type: ignore[attr-defined]
    data = ASK_TRUE if "ASK" in body else COUNTS if "SUM(" in body else json.dumps(
        {"head": {"vars": ["n"]}, "results": {"bindings": [{"n": {"type": "literal", "value": "0"}}]}}).encode()
    _answer(200, "application/sparql-results+json", data)(h)


def _cut_mid_answer(h: BaseHTTPRequestHandler) -> None:
    h.send_response(200)
    h.send_header("Content-Type", "application/sparql-results+json")
    h.send_header("Content-Length", "5000")
    h.end_headers()
    h.wfile.write(b'{"head": {"vars": ["objects"]}, "results": {"bind')
    h.wfile.flush()
    h.connection.shutdown(socket.SHUT_RDWR)


def _basic_only(user: str, password: str) -> Behaviour:
    import base64

    want = "Basic " + base64.b64encode(f"{user}:{password}".encode()).decode()

    def run(h: BaseHTTPRequestHandler) -> None:
        if h.headers.get("Authorization") != want:
            _answer(401, "text/html", b"<html><title>Unauthorized</title></html>",
                    {"WWW-Authenticate": 'Basic realm="fake"'})(h)
        else:
            _sparql_ok(h)
    return run


class Fake:
    def __init__(self, behaviour: Behaviour, tls: ssl.SSLContext | None = None) -> None:
        handler = type("H", (_Handler,), {"behaviour": staticmethod(behaviour), "seen": []})
        self.seen: list[dict[str, str]] = handler.seen  # type: ignore[attr-defined]
        handler.seen = self.seen  # type: ignore[attr-defined]
        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), handler)
        if tls is not None:
            self.httpd.socket = tls.wrap_socket(self.httpd.socket, server_side=True)
        self.scheme = "https" if tls else "http"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"{self.scheme}://127.0.0.1:{self.httpd.server_address[1]}/ds/query"

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def _patch_seen(fake: Fake) -> None:
    """Let behaviours read the request log (``h.seen``)."""
    fake.httpd.RequestHandlerClass.seen = fake.seen  # type: ignore[attr-defined]


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> Iterator[Callable[..., Fake]]:
    for k in CREDS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("NETRC", "/nonexistent/netrc")
    made: list[Fake] = []

    def make(behaviour: Behaviour, tls: ssl.SSLContext | None = None) -> Fake:
        f = Fake(behaviour, tls)
        _patch_seen(f)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()


def _one_error(res: object, *secrets: str) -> str:
    err, out = res.err, res.out  # type: ignore[attr-defined]
    assert res.code == 2, (res.code, err)  # type: ignore[attr-defined]
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err + out
    for s in secrets:
        assert s not in err + out
    return lines[0]


# -- redaction ------------------------------------------------------------------------------

userinfo = st.text(st.characters(codec="ascii", exclude_characters="/@#?\n\r\t "), min_size=1, max_size=20)


@settings(max_examples=60, deadline=None)
@given(user=userinfo, password=userinfo, path=st.from_regex(r"(/[a-z0-9]{0,8}){0,3}", fullmatch=True))
def test_redact_removes_user_info(user: str, password: str, path: str) -> None:
    url = f"https://{quote(user, safe='')}:{quote(password, safe='')}@db.example.org:3030{path}"
    assert redact_url(url) == f"https://db.example.org:3030{path}"
    text = f"cannot reach {url}: refused; also http://{quote(user, safe='')}@h/x"
    assert redact(text) == f"cannot reach https://db.example.org:3030{path}: refused; also http://h/x"
    clean_url, creds = credentials_for(url, env={})
    assert clean_url == redact_url(url) and creds.source == "url"


def test_credentials_order(tmp_path: Path) -> None:
    netrc = tmp_path / "netrc"
    netrc.write_text("machine db.example.org login nuser password npass\n")
    netrc.chmod(0o600)
    base = "http://db.example.org/ds/query"
    assert credentials_for(base, {"NETRC": str(netrc)})[1].source == "netrc"
    assert credentials_for(base, {"NETRC": str(netrc), "SRP_SPARQL_USER": "u", "SRP_SPARQL_PASSWORD": "p"})[1].source == "env"
    env = {"NETRC": str(netrc), "SRP_SPARQL_USER": "u", "SRP_SPARQL_TOKEN": "tok"}
    assert credentials_for(base, env)[1].header == "Bearer tok"
    assert credentials_for("http://a:b@db.example.org/ds/query", env)[1].source == "url"
    assert credentials_for("http://other.org/q", {"NETRC": str(netrc)})[1].source == "none"


# -- credentials reach the server --------------------------------------------------------------

def test_basic_from_env_url_and_netrc(fake: Callable[..., Fake], monkeypatch: pytest.MonkeyPatch,
                                      tmp_path: Path, cli) -> None:
    server = fake(_basic_only("robot", SECRET))
    monkeypatch.setenv("SRP_SPARQL_USER", "robot")
    monkeypatch.setenv("SRP_SPARQL_PASSWORD", SECRET)
    res = cli("--endpoint", server.url, "kb", "show", "--json")
    assert res.code == 0, res.err
    monkeypatch.delenv("SRP_SPARQL_USER")
    monkeypatch.delenv("SRP_SPARQL_PASSWORD")
    with_info = server.url.replace("://", f"://robot:{quote(SECRET)}@")
    res = cli("--endpoint", with_info, "kb", "show", "--json")
    assert res.code == 0, res.err
    assert res.json()["kb"] == server.url and SECRET not in res.out
    netrc = tmp_path / "netrc"
    netrc.write_text(f"machine 127.0.0.1 login robot password {SECRET}\n")
    netrc.chmod(0o600)
    monkeypatch.setenv("NETRC", str(netrc))
    assert cli("--endpoint", server.url, "kb", "show").code == 0
    assert all(s["auth"].startswith("Basic ") for s in server.seen)


def test_bearer_token(fake: Callable[..., Fake], monkeypatch: pytest.MonkeyPatch) -> None:
    server = fake(_sparql_ok)
    monkeypatch.setenv("SRP_SPARQL_TOKEN", "tok-123")
    KnowledgeBase.remote(server.url).show()
    assert {s["auth"] for s in server.seen} == {"Bearer tok-123"}


# -- bad servers: exit 2, one error line, no secret, no traceback --------------------------------

def test_wrong_credentials(fake: Callable[..., Fake], monkeypatch: pytest.MonkeyPatch, cli) -> None:
    server = fake(_basic_only("robot", "right"))
    monkeypatch.setenv("SRP_SPARQL_USER", "robot")
    monkeypatch.setenv("SRP_SPARQL_PASSWORD", SECRET)
    line = _one_error(cli("--endpoint", server.url, "kb", "show"), SECRET)
    assert "401" in line and "SRP_SPARQL_USER" in line
    monkeypatch.delenv("SRP_SPARQL_USER")
    bad_url = server.url.replace("://", f"://robot:{SECRET}@")
    line = _one_error(cli("--endpoint", bad_url, "kb", "tasks"), SECRET)
    assert "401" in line and server.url in line
    line = _one_error(cli("--endpoint", server.url, "kb", "show"), SECRET)
    assert "needs credentials" in line


def test_expired_token(fake: Callable[..., Fake], monkeypatch: pytest.MonkeyPatch, cli) -> None:
    server = fake(_answer(401, "application/json", b'{"error": "token expired"}',
                          {"WWW-Authenticate": 'Bearer error="invalid_token", error_description="expired"'}))
    monkeypatch.setenv("SRP_SPARQL_TOKEN", SECRET)
    line = _one_error(cli("--endpoint", server.url, "kb", "show"), SECRET)
    assert "SRP_SPARQL_TOKEN" in line and "expired" in line


def test_server_down(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SRP_SPARQL_PASSWORD", SECRET)
    url = f"http://robot:{SECRET}@127.0.0.1:{free_port()}/ds/query"
    line = _one_error(cli("--endpoint", url, "kb", "show"), SECRET)
    assert "cannot reach" in line


@pytest.mark.parametrize("command", [("kb", "show"), ("kb", "tasks"), ("kb", "query", "SELECT * { ?s ?p ?o }")])
def test_server_answers_html(fake: Callable[..., Fake], cli, command: tuple[str, ...]) -> None:
    server = fake(_answer(200, "text/html; charset=utf-8", b"<html><title>Welcome to nginx</title></html>"))
    line = _one_error(cli("--endpoint", server.url, *command))
    assert "HTML" in line


def test_server_closes_mid_answer(fake: Callable[..., Fake], cli) -> None:
    server = fake(_cut_mid_answer)
    line = _one_error(cli("--endpoint", server.url, "kb", "show"))
    assert "closed the connection" in line


def test_server_500_html_page(fake: Callable[..., Fake], cli) -> None:
    server = fake(_answer(500, "text/html", b"<html><head><title>Internal Error</title></head><body>x</body></html>"))
    line = _one_error(cli("--endpoint", server.url, "kb", "show"))
    assert "500" in line and "Internal Error" in line and "<" not in line


def test_wrong_password_on_fuseki_changes_nothing(fuseki_server: Server, monkeypatch: pytest.MonkeyPatch,
                                                  cli, tmp_path: Path) -> None:
    for k, v in fuseki_server.env.items():
        monkeypatch.setenv(k, v)
    good = KnowledgeBase.remote(fuseki_server.url)
    good.clear()
    good.backend.write([], ["<urn:a> <urn:b> <urn:c> ."])
    ttl = tmp_path / "x.ttl"
    ttl.write_text("<urn:x> <urn:y> <urn:z> .\n")
    monkeypatch.setenv("SRP_SPARQL_PASSWORD", SECRET)
    line = _one_error(cli("--endpoint", fuseki_server.url, "kb", "import", str(ttl)), SECRET)
    assert "401" in line
    assert good.show()["triples"] == 1  # good's credentials were read when it was opened


# -- TLS ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cert(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed: no self-signed certificate for the TLS test")
    d = tmp_path_factory.mktemp("tls")
    crt, key = d / "ca.pem", d / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(crt),
                    "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True, timeout=60)
    return crt, key


def test_https_with_ca_bundle(fake: Callable[..., Fake], cert: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch,
                              cli, tmp_path: Path) -> None:
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.load_cert_chain(str(cert[0]), str(cert[1]))
    server = fake(_sparql_ok, tls=ctx)
    line = _one_error(cli("--endpoint", server.url, "kb", "show"))
    assert "not trusted" in line and "SRP_SPARQL_CA" in line
    monkeypatch.setenv("SRP_SPARQL_CA", str(cert[0]))
    res = cli("--endpoint", server.url, "kb", "show", "--json")
    assert res.code == 0, res.err
    monkeypatch.setenv("SRP_SPARQL_CA", str(tmp_path / "missing.pem"))
    with pytest.raises(KBError, match="SRP_SPARQL_CA"):
        KnowledgeBase.remote(server.url)
