"""The pybullet connection: one :class:`SimClient` owns one physics client id (no global client)."""

from __future__ import annotations

import contextlib
import os
import sys
from types import TracebackType

import pybullet as p

from srp_kb.errors import InputError

#: physics time step (s); pybullet's default, 240 Hz
TIME_STEP = 1.0 / 240.0
GRAVITY = -9.81


def display_available() -> bool:
    """Whether a GUI window can be opened here (an X or Wayland display, or macOS/Windows)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class SimClient:
    """A pybullet physics client: DIRECT by default, GUI on request where a display exists.

    Use as a context manager or call :meth:`close`. Every pybullet call in srp passes
    ``physicsClientId=client.id``.
    """

    def __init__(self, gui: bool = False, time_step: float = TIME_STEP) -> None:
        if gui and not display_available():
            raise InputError(
                "--gui needs a display (DISPLAY is not set); run without --gui for headless pybullet"
            )
        mode = p.GUI if gui else p.DIRECT
        cid = p.connect(mode)
        if cid < 0:
            raise InputError("could not open the pybullet GUI (is another GUI window open?); run without --gui")
        self.id: int = cid
        self.gui: bool = gui
        self.time_step: float = time_step
        self._open = True
        p.setGravity(0.0, 0.0, GRAVITY, physicsClientId=cid)
        p.setTimeStep(time_step, physicsClientId=cid)
        if gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=cid)

    @property
    def is_open(self) -> bool:
        return self._open

    def close(self) -> None:
        """Disconnect (idempotent)."""
        if self._open:
            self._open = False
            with contextlib.suppress(p.error):  # already gone
                p.disconnect(physicsClientId=self.id)

    def __enter__(self) -> SimClient:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten client must not leak a physics server
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()
