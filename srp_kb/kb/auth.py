"""Credentials and TLS for a SPARQL server, and the one URL redaction of every message.

Where the credentials of an endpoint come from, first found wins:

1. user-info in the URL, ``http://user:pass@host/ds/query`` (percent-decoded): HTTP basic;
2. ``SRP_SPARQL_TOKEN``: ``Authorization: Bearer <token>``;
3. ``SRP_SPARQL_USER`` and ``SRP_SPARQL_PASSWORD``: HTTP basic;
4. ``~/.netrc`` (or ``$NETRC``), the entry of the endpoint's host: HTTP basic.

The header is sent with every request (preemptive: Fuseki and most proxies accept it on
the first request, so no 401 round trip). ``https`` endpoints are verified against the
system certificates, or against the CA bundle named by ``SRP_SPARQL_CA``.

No message, log line, ``kb show`` or JSON ever shows a URL with its user-info:
:func:`redact_url` strips it from one URL and :func:`redact` from any text; the remote
back end builds every message through them.
"""

from __future__ import annotations

import base64
import netrc
import os
import re
import ssl
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit, urlunsplit

from srp_kb.errors import KBError
from srp_kb.paths import expand_user

_USERINFO = re.compile(r"(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*://)[^/@\s]*@")


def redact_url(url: str) -> str:
    """``url`` without its user-info: ``http://u:p@h:1/q`` -> ``http://h:1/q``."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return redact(url)
    if "@" not in parts.netloc:
        return redact(url)
    host = parts.netloc.rsplit("@", 1)[1]
    return urlunsplit((parts.scheme, host, parts.path, parts.query, parts.fragment))


def redact(text: str) -> str:
    """Any text with the user-info of every ``scheme://user:pass@`` in it removed."""
    return _USERINFO.sub(lambda m: m.group("scheme"), text)


@dataclass(frozen=True)
class Credentials:
    """An ``Authorization`` header value and where it came from (never the secret itself)."""

    header: str | None = None
    #: "url", "token", "env", "netrc" or "none": named in 401/403 messages
    source: str = "none"

    def describe(self) -> str:
        return {
            "url": "the user name and password in the endpoint URL",
            "token": "the bearer token in SRP_SPARQL_TOKEN",
            "env": "SRP_SPARQL_USER / SRP_SPARQL_PASSWORD",
            "netrc": "the ~/.netrc entry of this host",
            "none": "no credentials (set SRP_SPARQL_USER and SRP_SPARQL_PASSWORD, SRP_SPARQL_TOKEN or ~/.netrc)",
        }[self.source]


def _basic(user: str, password: str) -> str:
    return "Basic " + base64.b64encode(f"{user}:{password}".encode()).decode("ascii")


def split_url(url: str) -> tuple[str, str | None, str | None]:
    """(URL without user-info, user, password), user and password percent-decoded."""
    parts = urlsplit(url)
    if "@" not in parts.netloc:
        return url, None, None
    info, host = parts.netloc.rsplit("@", 1)
    user, _, password = info.partition(":")
    clean = urlunsplit((parts.scheme, host, parts.path, parts.query, parts.fragment))
    return clean, unquote(user), unquote(password)


def _from_netrc(host: str, env: dict[str, str]) -> tuple[str, str] | None:
    path = Path(env.get("NETRC") or Path.home() / ".netrc")
    if not path.is_file():
        return None
    try:
        entry = netrc.netrc(str(path)).authenticators(host)
    except (netrc.NetrcParseError, OSError) as exc:
        raise KBError(f"cannot read {path}: {redact(str(getattr(exc, 'msg', exc)))}") from exc
    if not entry:
        return None
    login, _, password = entry
    return login or "", password or ""


def credentials_for(url: str, env: dict[str, str] | None = None) -> tuple[str, Credentials]:
    """The request URL (no user-info) and the credentials for ``url`` (module docstring)."""
    env = dict(os.environ) if env is None else env
    clean, user, password = split_url(url)
    if user is not None:
        return clean, Credentials(_basic(user, password or ""), "url")
    token = env.get("SRP_SPARQL_TOKEN", "").strip()
    if token:
        return clean, Credentials(f"Bearer {token}", "token")
    if env.get("SRP_SPARQL_USER"):
        return clean, Credentials(_basic(env["SRP_SPARQL_USER"], env.get("SRP_SPARQL_PASSWORD", "")), "env")
    host = urlsplit(clean).hostname or ""
    found = _from_netrc(host, env) if host else None
    if found is not None:
        return clean, Credentials(_basic(*found), "netrc")
    return clean, Credentials()


def ssl_context(env: dict[str, str] | None = None) -> ssl.SSLContext:
    """System certificates, or the CA bundle named by ``SRP_SPARQL_CA``."""
    env = dict(os.environ) if env is None else env
    ca = env.get("SRP_SPARQL_CA", "").strip()
    if not ca:
        return ssl.create_default_context()
    path = expand_user(ca)
    if not path.is_file():
        raise KBError(f"SRP_SPARQL_CA names {path}, which is not a file (a PEM CA bundle is expected)")
    try:
        return ssl.create_default_context(cafile=str(path))
    except (ssl.SSLError, OSError) as exc:
        raise KBError(f"SRP_SPARQL_CA: {path} is not a readable PEM CA bundle: {exc}") from exc
