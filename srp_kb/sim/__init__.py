"""srp_kb.sim: the pybullet side of srp.

Robot side (sim-robot): ``client`` (SimClient), ``fetch`` (Fetch and fetch.urdf), ``bodies``
(compounds from catalog parts), ``world`` (World.from_scene, ground truth), ``arm`` (IK and
joint motion), ``manipulation`` (pick, place), ``faults`` (FaultInjection).
Sensing side (sim-sense): ``camera``, ``detector``, ``occupancy``, ``navigation``, ``drawing``.
Shared: ``clock`` (SimClock), ``primitive`` (PrimitiveResult).
"""

from __future__ import annotations

import os
import sys


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers so the banner goes to /dev/null, not to stdout at exit."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def _import_pybullet_quietly() -> None:
    """pybullet's C module prints a build banner when first imported, which would sit among
    the ``error:`` lines of stderr; import it once here with stdout and stderr pointed away."""
    if "pybullet" in sys.modules:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
            import pybullet  # noqa: F401

            _flush_c_stdio()
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


_import_pybullet_quietly()
