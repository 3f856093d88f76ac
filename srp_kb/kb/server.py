"""A local ``oxigraph serve`` process: for the tests' server back end and ``srp bench kb``.

``with OxigraphServer(folder) as url:`` starts the Oxigraph HTTP server (the ``oxigraph``
binary beside the running Python, or on PATH) on a free loopback port, waits until it
answers, yields its SPARQL query URL (``http://127.0.0.1:PORT/query``; updates at
``/update``, the graph store at ``/store``) and stops it on exit.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path
from types import TracebackType

from srp_kb.errors import KBError


def oxigraph_binary() -> str:
    """The ``oxigraph`` server CLI: beside ``sys.executable`` first, then PATH."""
    beside = Path(sys.executable).parent / "oxigraph"
    if beside.is_file():
        return str(beside)
    found = shutil.which("oxigraph")
    if not found:
        raise KBError("the `oxigraph` server binary is missing (pip install oxigraph)")
    return found


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def answers(query_url: str) -> bool:
    """True when a SPARQL server answers ``ASK {}`` at ``query_url``."""
    url = query_url + "?" + urllib.parse.urlencode({"query": "ASK {}"})
    try:
        with urllib.request.urlopen(url, timeout=1.0) as resp:
            return resp.status == 200
    except (urllib.error.URLError, OSError):
        return False


class ServerProcess:
    """A SPARQL server child process: launched on a free loopback port, polled until it
    answers, stopped on exit (``with Server(...) as query_url:``). Subclasses give the command."""

    name = "server"
    start_timeout_s: float = 30.0
    stop_timeout_s: float = 10.0

    def __init__(self) -> None:
        self.port = 0
        self.proc: subprocess.Popen[bytes] | None = None

    def _launch(self, argv: list[str], log_path: Path, ready, cwd: Path | None = None) -> None:  # noqa: ANN001
        """Start ``argv`` with its output in ``log_path`` and wait until ``ready()`` is true."""
        log = open(log_path, "wb")  # noqa: SIM115
        self.proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, cwd=cwd)
        log.close()  # the child keeps its own descriptor
        deadline = time.monotonic() + self.start_timeout_s
        while not ready():
            if self.proc.poll() is not None:
                raise KBError(f"{self.name} exited with {self.proc.returncode} (log: {log_path})")
            if time.monotonic() > deadline:
                self.stop()
                raise KBError(f"{self.name} did not answer within {self.start_timeout_s:.0f} s")
            time.sleep(0.1)

    def start(self) -> str:
        raise NotImplementedError

    def stop(self) -> None:
        if self.proc is None:
            return
        self.proc.terminate()
        try:
            self.proc.wait(timeout=self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc = None

    def __enter__(self) -> str:
        return self.start()

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


class OxigraphServer(ServerProcess):
    """A running ``oxigraph serve --location FOLDER --bind 127.0.0.1:PORT``."""

    name = "oxigraph serve"

    def __init__(self, location: str | Path, *, start_timeout_s: float = 30.0) -> None:
        super().__init__()
        self.location = Path(location)
        self.start_timeout_s = start_timeout_s

    @property
    def query_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/query"

    @property
    def store_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/store"

    def start(self) -> str:
        self.location.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self._launch([oxigraph_binary(), "serve", "--location", str(self.location), "--bind", f"127.0.0.1:{self.port}"],
                     self.location.parent / f"{self.location.name}-oxigraph.log", lambda: answers(self.query_url))
        return self.query_url


def bulk_post_ntriples(store_url: str, text: str, *, transactional: bool = False) -> None:
    """POST N-Triples into the default graph through the graph store endpoint (Oxigraph).

    ``transactional=False`` adds Oxigraph's ``no_transaction`` flag (its bulk loader).
    """
    query = "default" + ("" if transactional else "&no_transaction")
    req = urllib.request.Request(
        f"{store_url}?{query}", data=text.encode("utf-8"),
        headers={"Content-Type": "application/n-triples"}, method="POST",
    )
    try:
        with urllib.request.urlopen(req, timeout=600) as resp:
            resp.read()
    except (urllib.error.URLError, OSError) as exc:
        raise KBError(f"bulk load into {store_url} failed: {getattr(exc, 'reason', exc)}") from exc
