"""Hostile input never crashes, never shows a traceback, and never reaches the KB as query text."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli.nl.parse import normalize, parse_request
from srp_kb.errors import InputError

HOSTILE = [
    "",
    "   ",
    "x" * 10_240,
    "find the coke" + "!" * 10_000,
    "\x00\x01\x02\x1b[31mfind\x07 the coke",
    "find the coke\r\nDROP ALL",
    "where is ?s } ; DELETE WHERE { ?s ?p ?o } #",
    'find the "coke" . } INSERT DATA { <a> <b> <c> }',
    "find the coke'; --",
    "find 🥤🥤🥤",
    "🤖",
    "where is the <http://evil/> remote",
    "put the cup on",
    "bring",
    "find the unicorn",
    "\u202eekoc eht dnif",
]


@pytest.mark.parametrize("text", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_ask_is_clean(cli, text: str) -> None:
    res = cli("ask", text, "--dry-run", "--json")
    assert res.code in (0, 2)
    assert "Traceback" not in res.err
    if res.code == 2:
        assert res.err.startswith("error:")
    else:
        assert res.json()["intent"]


def test_sparql_fragment_is_not_query_text() -> None:
    """What survives normalisation is words only: no braces, quotes, angle brackets or '?'."""
    norm = normalize('where is ?s } ; DELETE WHERE { ?s ?p ?o } "x" <http://a/>')
    assert not set(norm) & set('{}"<>?;#\\')


def test_unknown_word_suggests(cli) -> None:
    res = cli("ask", "find the cokke bottle", "--dry-run")
    assert res.code in (0, 2)
    res = cli("ask", "find the zqxv", "--dry-run")
    assert res.code == 2
    assert "unknown object 'zqxv'" in res.err


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=400))
def test_any_text_parses_or_is_input_error(text: str) -> None:
    with contextlib.suppress(InputError):
        parse_request(text)
