"""The one exception root of srp.

Every error a user can cause is an :class:`SrpError` subclass carrying the user-facing
message; the CLI turns it into ``error: ...`` lines on stderr and its ``exit_code``.
Nothing else in the code base prints tracebacks for expected failures.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


class SrpError(Exception):
    """Root of all srp errors. ``lines`` are printed one per ``error:`` line."""

    exit_code: int = 2

    def __init__(self, message: str | Sequence[str]) -> None:
        lines = [message] if isinstance(message, str) else list(message)
        if not lines:
            lines = ["unknown error"]
        self.lines: list[str] = lines
        super().__init__("\n".join(lines))


class InputError(SrpError):
    """Bad input: a file, an option, an unknown name. Exit code 2."""

    exit_code = 2


class SceneError(InputError):
    """A scene file that breaks the format of CONTRACT section 1 (one line per problem)."""


class UnknownNameError(InputError):
    """An unknown object, class, task or option value, with the nearest valid choices."""

    def __init__(self, kind: str, name: str, choices: Iterable[str]) -> None:
        from rapidfuzz import process

        options = sorted(set(choices))
        best = [m[0] for m in process.extract(name, options, limit=3, score_cutoff=60)]
        msg = f"unknown {kind} '{name}'"
        if best:
            msg += "; did you mean " + " or ".join(f"'{b}'" for b in best) + "?"
        super().__init__(msg)
        self.kind = kind
        self.name = name
        self.suggestions = best


class KBError(SrpError):
    """The knowledge base refused an operation (bad query, unreachable endpoint)."""

    exit_code = 2


class PlanningError(SrpError):
    """A planning request that cannot be posed (exit 2)."""

    exit_code = 2


class TaskFailed(SrpError):
    """The request was understood but failed: goal not reached, not found, unsolvable."""

    exit_code = 1
