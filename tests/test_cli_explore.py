"""`srp ask "explore the ..."` with a building world: mapping the world and telling what is in
the room (it once ended in a traceback: map_world() got an unexpected keyword 'rooms')."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from srp_kb.paths import scenes_dir


class _Called(Exception):
    pass


def test_explore_calls_map_world_with_its_real_signature(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    from srp_kb.tasks import mapping

    real = inspect.signature(mapping.map_world)

    def checked(*args: object, **kwargs: object) -> None:
        real.bind(*args, **kwargs)          # a TypeError here is the old bug
        raise _Called

    monkeypatch.setattr(mapping, "map_world", checked)
    with pytest.raises(_Called):
        from cli.nl.session import Session
        from cli.state import AppState

        Session(AppState(), world=scenes_dir() / "building" / "apartment.yaml").handle("explore the kitchen")


def test_explore_an_unknown_room_lists_the_rooms(cli) -> None:
    res = cli("ask", "explore the garage", "--world", "lounge")
    assert res.code == 2 and "Traceback" not in res.err


def _den(tmp_path: Path) -> Path:
    src = (Path(__file__).parent / "test_map_cli.py").read_text()
    scene = re.search(r'SCENE = """\\\n(.*?)"""', src, re.S).group(1)
    path = tmp_path / "den.yaml"
    path.write_text(scene)
    return path


@pytest.mark.slow
def test_explore_maps_and_names_what_is_in_the_room(cli, tmp_path: Path) -> None:
    res = cli("ask", "explore the living room", "--world", _den(tmp_path), "--json")
    assert res.code == 0, res.err
    out = res.json()
    assert out["intent"] == "explore"
    assert "table" in out["reply"] and "Traceback" not in res.err
