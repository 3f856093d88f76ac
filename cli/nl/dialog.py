"""Asking back: when the front end is not sure, the shell offers its best readings and acts
only on the one the user picks (never on a guess)."""

from __future__ import annotations

from collections.abc import Callable

from cli.nl.readings import Reading
from cli.nl.understand import NotSure
from srp_kb.errors import InputError

YES = frozenset({"y", "yes", "yeah", "yep", "ok", "okay", "sure", "1"})


def offer(readings: list[Reading]) -> str:
    """The question: "Did you mean 1) find the coke, 2) where is the coke? (number or no) "."""
    if len(readings) == 1:
        return f"Did you mean '{readings[0].canonical()}'? (yes or no) "
    options = ", ".join(f"{i}) {r.canonical()}" for i, r in enumerate(readings, start=1))
    return f"Did you mean {options}? (number or no) "


def pick(readings: list[Reading], answer: str | None) -> Reading:
    """The reading the user chose; :class:`InputError` (nothing done) for anything else."""
    said = (answer or "").strip().lower().rstrip(".!")
    chosen = None
    if said.isdigit() and 1 <= int(said) <= len(readings):
        chosen = readings[int(said) - 1]
    elif said in YES:
        chosen = readings[0]
    if chosen is None:
        raise InputError("nothing done; say it another way, or 'help'")
    return Reading(chosen.intent, chosen.args, 1.0, "user")


def clarify(read_reading: Callable[[str], Reading], ask: Callable[[str], str | None], text: str) -> Reading:
    """``read_reading(text)``, and where it is not sure, the user's pick among its readings."""
    try:
        return read_reading(text)
    except NotSure as exc:
        return pick(exc.readings, ask(offer(exc.readings)))
