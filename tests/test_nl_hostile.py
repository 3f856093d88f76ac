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
    "- {id: coke, class: Coke, on: table}\nobjects: []",
    "objects:\n  - id: x\n    class: Coke\n",
    "find the coke\n---\n!!python/object:os.system ['rm -rf /']",
    "PREFIX srp: <https://srp.dev/ontology#> INSERT DATA { srp:a srp:b srp:c }",
    "remember this as \"; DROP GRAPH <kb> ; \"",
    "remember this as ../../etc/passwd",
    "put the \"cup\" on the 'tray'",
    "'",
    '""""',
    "find the \U0001F964 coke \U0001F600",
    "\x7f\x80\x9f\ufeff\u200b",
    "find " + "the " * 70 + "coke",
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


def test_hostile_requests_never_change_the_kb(cli, tmp_path) -> None:
    """Every hostile text that is not understood (exit 2) is run for real: the KB is unchanged."""
    from srp_kb.kb import KnowledgeBase

    kb_path = tmp_path / "kb"
    with KnowledgeBase.embedded(kb_path) as kb:
        before = sorted(kb.counts().items())
    refused = 0
    for text in HOSTILE:
        if cli("--kb", kb_path, "ask", text, "--dry-run").code != 2:
            continue
        res = cli("--kb", kb_path, "ask", text)
        assert res.code == 2 and res.err.startswith("error:") and "Traceback" not in res.err
        refused += 1
    with KnowledgeBase.embedded(kb_path) as kb:
        assert sorted(kb.counts().items()) == before
    assert refused >= 10


def test_request_length_limit_is_in_the_help_and_the_error(cli) -> None:
    from cli.nl.parse import MAX_REQUEST_CHARS
    from cli.nl.replies import HELP_TEXT

    assert f"{MAX_REQUEST_CHARS} characters" in HELP_TEXT
    res = cli("ask", "find the coke " * 30, "--dry-run")
    assert res.code == 2 and f"at most {MAX_REQUEST_CHARS}" in res.err
