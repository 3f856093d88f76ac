"""A local Apache Jena Fuseki for the tests and ``srp bench kb``: the second real server.

:func:`fuseki_jar` returns ``jena-fuseki-server-5.6.0.jar`` from the cache folder
(``$SRP_FUSEKI_CACHE``, default ``~/.cache/srp/fuseki``), fetching it once per machine with
``mvn dependency:copy`` from Maven Central when it is missing (a file lock keeps
concurrent test runs from fetching twice). ``with FusekiServer() as url:`` starts
``java -jar ... --mem --update --localhost --port P --passwd FILE --auth=basic /ds`` (or
``--tdb2 --loc=DIR`` for a persistent TDB2 database, :func:`tdb2_load` bulk-loads one) on a
free loopback port, waits until it answers, yields the query URL
(``http://127.0.0.1:P/ds/query``; updates at ``/ds/update``, the graph store at ``/ds/data``)
and stops it. The server requires HTTP basic auth as ``user`` / ``password``.
"""

from __future__ import annotations

import base64
import fcntl
import os
import secrets
import shutil
import subprocess
import tempfile
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

from srp_kb.errors import KBError
from srp_kb.kb.server import ServerProcess, free_port

VERSION = "5.6.0"
ARTIFACT = f"org.apache.jena:jena-fuseki-server:{VERSION}"
JAR = f"jena-fuseki-server-{VERSION}.jar"

#: JVM flags every Fuseki here runs with: HotSpot does not compile methods over 8000 bytes of
#: bytecode, and ARQ's SPARQL tokenizer (the JavaCC ``ARQParserTokenManager.jjMoveNfa_0``,
#: 14 780 bytes) is one, so it stays interpreted for the life of the server: 39 % of
#: Fuseki's CPU samples (JFR) in a mix of memory queries and visit writes. Compiled, it
#: drops out of the profile. Deployments should pass it too (docs/deployment.md).
COMPILE_HUGE = ("-XX:-DontCompileHugeMethods",)


def cache_dir() -> Path:
    return Path(os.environ.get("SRP_FUSEKI_CACHE") or Path.home() / ".cache" / "srp" / "fuseki")


def tools_missing() -> str | None:
    """Why Fuseki cannot run here (no java, or no jar and no mvn to fetch it), else None."""
    if shutil.which("java") is None:
        return "java is not installed (Fuseki 5 needs Java 17)"
    if not (cache_dir() / JAR).is_file() and shutil.which("mvn") is None:
        return f"mvn is not installed and {cache_dir() / JAR} is not cached"
    return None


def fuseki_jar(timeout_s: float = 900.0) -> Path:
    """The cached Fuseki jar, fetched with ``mvn dependency:copy`` the first time."""
    folder = cache_dir()
    jar = folder / JAR
    if jar.is_file():
        return jar
    why = tools_missing()
    if why:
        raise KBError(f"cannot run Fuseki: {why}")
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be fetching it right now
        if jar.is_file():
            return jar
        tmp = Path(tempfile.mkdtemp(prefix=".fetch-", dir=folder))
        try:
            out = subprocess.run(
                ["mvn", "-q", "-B", "dependency:copy", f"-Dartifact={ARTIFACT}", f"-DoutputDirectory={tmp}"],
                capture_output=True, text=True, timeout=timeout_s, cwd=tmp,
            )
            got = tmp / JAR
            if out.returncode != 0 or not got.is_file():
                tail = (out.stdout + out.stderr).strip().splitlines()[-3:]
                raise KBError(f"mvn dependency:copy {ARTIFACT} failed: {' | '.join(tail)}")
            os.replace(got, jar)
        except subprocess.TimeoutExpired as exc:
            raise KBError(f"mvn dependency:copy {ARTIFACT} took over {timeout_s:.0f} s") from exc
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return jar


def _answers(url: str, auth: str) -> bool:
    req = urllib.request.Request(url + "?" + urllib.parse.urlencode({"query": "ASK {}"}),
                                 headers={"Authorization": auth})
    try:
        with urllib.request.urlopen(req, timeout=1.0) as resp:
            return resp.status == 200
    except (urllib.error.URLError, OSError):
        return False


class FusekiServer(ServerProcess):
    """A running Fuseki with one in-memory dataset ``/ds`` behind HTTP basic auth."""

    name = "Fuseki"
    stop_timeout_s = 15.0

    def __init__(self, folder: str | Path | None = None, *, user: str = "srp", password: str | None = None,
                 start_timeout_s: float = 120.0, heap: str = "1g",
                 jvm_flags: tuple[str, ...] = ("-XX:+UseSerialGC", "-XX:TieredStopAtLevel=1", *COMPILE_HUGE),
                 tdb2: str | Path | None = None) -> None:
        super().__init__()
        #: a TDB2 database folder to serve (persistent, e.g. one built by :func:`tdb2_load`); None: in-memory
        self.tdb2 = Path(tdb2) if tdb2 else None
        self.folder = Path(folder) if folder else Path(tempfile.mkdtemp(prefix="srp-fuseki-"))
        self.user = user
        self.password = password or secrets.token_urlsafe(12)
        self.start_timeout_s = start_timeout_s
        self.heap = heap
        #: the default starts fastest (tests); benchmarks pass COMPILE_HUGE alone (the JVM's own tuning)
        self.jvm_flags = jvm_flags

    @property
    def query_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/ds/query"

    @property
    def data_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/ds/data"

    @property
    def auth_header(self) -> str:
        return "Basic " + base64.b64encode(f"{self.user}:{self.password}".encode()).decode()

    @property
    def env(self) -> dict[str, str]:
        """The environment variables that give srp this server's credentials."""
        return {"SRP_SPARQL_USER": self.user, "SRP_SPARQL_PASSWORD": self.password}

    def start(self) -> str:
        jar = fuseki_jar()
        self.folder.mkdir(parents=True, exist_ok=True)
        passwd = self.folder / "passwd"
        passwd.write_text(f"{self.user}: {self.password}\n")
        passwd.chmod(0o600)
        self.port = free_port()
        self._launch(
            ["java", f"-Xmx{self.heap}", *self.jvm_flags, "-jar", str(jar),
             *(["--tdb2", f"--loc={self.tdb2}"] if self.tdb2 else ["--mem"]), "--update", "--localhost", "--port", str(self.port),
             f"--passwd={passwd}", "--auth=basic", "/ds"],
            self.folder / "fuseki.log", lambda: _answers(self.query_url, self.auth_header), cwd=self.folder)
        return self.query_url


def bulk_post_ntriples(data_url: str, text: str, auth: str) -> None:
    """POST N-Triples into the default graph through Fuseki's graph store endpoint (benchmarks)."""
    req = urllib.request.Request(
        f"{data_url}?default", data=text.encode("utf-8"),
        headers={"Content-Type": "application/n-triples", "Authorization": auth}, method="POST",
    )
    try:
        with urllib.request.urlopen(req, timeout=600) as resp:
            resp.read()
    except (urllib.error.URLError, OSError) as exc:
        raise KBError(f"bulk load into {data_url} failed: {getattr(exc, 'reason', exc)}") from exc


def tdb2_load(loc: Path, nt: Path, heap: str = "4g", timeout_s: float = 7200.0) -> None:
    """Bulk-load an N-Triples file into a new TDB2 database folder with Jena's ``tdb2.tdbloader``
    (in the Fuseki jar; offline, no server running on ``loc``): benchmarks at 10^6 observations,
    where POSTing 11 M triples into an in-memory dataset would take Fuseki too long here."""
    loc.mkdir(parents=True, exist_ok=True)
    out = subprocess.run(["java", f"-Xmx{heap}", *COMPILE_HUGE, "-cp", str(fuseki_jar()), "tdb2.tdbloader",
                          f"--loc={loc}", str(nt)], capture_output=True, text=True, timeout=timeout_s)
    if out.returncode != 0:
        tail = (out.stdout + out.stderr).strip().splitlines()[-3:]
        raise KBError(f"tdb2.tdbloader {nt} failed: {' | '.join(tail)}")
