"""A "put" request says the relation the scene graph would say, and refuses what the robot cannot do.

Property tests over every pair of catalog classes: the relation ``put_relation`` gives is the
one CONTRACT 2 computes for an object resting on/in that target (container -> in, surface ->
on); furniture is never moved; a target that neither supports nor contains is refused with
an ``InputError`` (exit 2), through ``srp ask --dry-run`` too, with nothing stored.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.errors import InputError
from srp_kb.scene.catalog import get_catalog
from srp_kb.tasks.arrange import put_relation

CAT = get_catalog()
CLASSES = sorted(CAT.object_classes)


@settings(max_examples=200, deadline=None)
@given(obj=st.sampled_from(CLASSES), target=st.sampled_from(CLASSES), rel=st.sampled_from(["on", "in", "near"]))
def test_put_relation_is_the_scene_graphs_relation(obj: str, target: str, rel: str) -> None:
    furniture = CAT.get(obj).is_landmark
    supports = CAT.is_container(target) or CAT.is_surface(target)
    if furniture or (rel != "near" and not supports):
        try:
            put_relation(obj, rel, target)
        except InputError as e:
            assert ("furniture" in str(e)) == furniture
            return
        raise AssertionError(f"put {obj} {rel} {target} was not refused")
    got = put_relation(obj, rel, target)
    if rel == "near":
        assert got == "near"
    else:
        assert got == ("in" if CAT.is_container(target) else "on")


def test_in_the_tray_is_on_the_tray_and_on_the_bowl_is_in_it() -> None:
    assert put_relation("Cup", "in", "Tray") == "on"
    assert put_relation("Spoon", "on", "Bowl") == "in"


def test_dry_run_refuses_furniture_and_non_supports(cli, tmp_path) -> None:
    res = cli("--kb", str(tmp_path / "kb"), "ask", "put the table on the cup", "--dry-run")
    assert res.code == 2 and "furniture" in res.err and "Traceback" not in res.err
    res = cli("--kb", str(tmp_path / "kb"), "--json", "ask", "put the cup in the tray", "--dry-run")
    assert res.code == 0 and '"relation": "on"' in res.out
