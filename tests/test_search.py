"""Search (seed 5.5): a seeded find on a small world, `srp find` JSON, bad input, where."""

from __future__ import annotations

from pathlib import Path

import pytest

SMALL = """srp_scene: 1
name: two_rooms
kind: building
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [4, 0], [4, 4], [0, 4]]}
  - {id: living_room, class: LivingRoom, polygon: [[4, 0], [8, 0], [8, 4], [4, 4]]}
walls:
  - {from: [0, 0], to: [8, 0]}
  - {from: [8, 0], to: [8, 4]}
  - {from: [8, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
  - {from: [4, 0], to: [4, 1.4]}
  - {from: [4, 2.8], to: [4, 4]}
robot: {pose: [6.0, 2.0, 3.1415927]}
objects:
  - {id: table, class: Table, pose: [2.0, 2.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: sofa, class: Sofa, pose: [6.5, 3.4, 0.0, 0.0, 0.0, 3.1415927]}
  - {id: cup, class: Cup}
placements:
  cup:
    - {p: 0.7, on: table}
    - {p: 0.3, on: sofa}
"""


@pytest.fixture
def small_world(tmp_path: Path) -> Path:
    path = tmp_path / "two_rooms.yaml"
    path.write_text(SMALL)
    return path


def test_seeded_find_succeeds_and_repeats(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.search import find

    scene = load_scene(small_world)
    a = find(None, scene, "cup", "ihs", "unknown", seed=3, env="geometric", budget_s=120)
    b = find(None, scene, "cup", "ihs", "unknown", seed=3, env="geometric", budget_s=120)
    assert a.found and a.object_id == "cup"
    assert 0 < a.search_time_s <= 120 and a.views >= 1 and 0 < a.spl <= 1
    assert (a.views, a.search_time_s, a.path_m) == (b.views, b.search_time_s, b.path_m)
    assert max(a.select_ms) < 1000


def test_find_in_pybullet_with_a_tiny_budget(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.search import find

    res = find(None, load_scene(small_world), "Cup", "ids", "known-dynamic", seed=1, env="sim", budget_s=60)
    assert res.found and res.object_id == "cup"
    assert res.search_time_s <= 60 and res.path_m > 0


def test_cli_find_json(cli, small_world: Path) -> None:
    res = cli("find", "cup", "--world", str(small_world), "--env", "geometric", "--seed", "3", "--json")
    assert res.code == 0, res.err
    out = res.json()
    for key in ("target", "found", "object_id", "views", "search_time_s", "path_m", "strategy", "prior", "seed", "spl",
                "stop"):
        assert key in out
    assert out["target"] == "Cup" and out["found"] is True and out["object_id"] == "cup"
    assert out["strategy"] == "ihs" and out["prior"] == "unknown" and out["seed"] == 3 and out["stop"] == "found"


def test_cli_find_unknown_object_and_strategy(cli, small_world: Path) -> None:
    res = cli("find", "cupp", "--world", str(small_world), "--env", "geometric")
    assert res.code == 2
    assert "error:" in res.err and "did you mean" in res.err and "cup" in res.err
    res = cli("find", "cup", "--world", str(small_world), "--strategy", "ihz")
    assert res.code == 2 and "ihs" in res.err
    res = cli("find", "cup", "--world", "no_such_world")
    assert res.code == 2 and "error:" in res.err


def test_where_ranks_the_likely_places(small_world: Path) -> None:
    from srp_kb.scene import load_scene
    from srp_kb.tasks.answers import where

    scene = load_scene(small_world)
    answer = where(None, scene, "Cup")
    assert answer.basis == "common sense" and answer.places
    ps = [pl.p for pl in answer.places]
    assert all(0 <= p <= 1 for p in ps) and ps == sorted(ps, reverse=True)
    assert {pl.landmark for pl in answer.places} <= {"table", "sofa"}


def test_memories_follow_the_support_chain() -> None:
    from ruamel.yaml import YAML

    from srp_kb.scene.loader import scene_from_dict
    from srp_kb.tasks.memories import generate_visits, pair_relations

    doc = YAML(typ="safe").load(SMALL)
    doc["objects"].append({"id": "box", "class": "Box", "on": "table"})
    doc["placements"]["cup"] = [{"p": 1.0, "in": "box"}]
    scene = scene_from_dict(doc)
    rel = pair_relations(scene, ["cup"], ["box", "table", "sofa"])
    assert rel == {("cup", "box"): "In", ("cup", "table"): "On", ("cup", "sofa"): "Disjoint"}
    obs = generate_visits(scene, ["cup"], ["box", "table", "sofa"], visits=5, seed=1)
    assert obs and {o.relation for o in obs} <= {"In", "On", "Disjoint", "Proximity"}
    assert len({o.visit for o in obs}) <= 5


# ----------------------------------------------------------------- srp bench search's own parts
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.tuples(_coord, _coord, _coord), st.lists(st.tuples(_coord, _coord, _coord), min_size=1, max_size=4),
       st.lists(st.tuples(_coord, _coord, _coord, st.floats(0.05, 1.5), st.floats(0.05, 1.5), st.floats(0.05, 1.5)),
                min_size=1, max_size=3))
def test_slab_test_equals_points_along_the_segment(start, ends, boxes) -> None:
    """The geometric stand-in's furniture occlusion: the slab test says a segment crosses a box
    exactly when some point along it lies inside (dense sampling; near-tangent cases skipped)."""
    import numpy as np

    from srp_kb.bench.search_envs import segment_hits_boxes

    s = np.array(start)
    e = np.array(ends)
    c = np.array([b[:3] for b in boxes])
    h = np.array([b[3:] for b in boxes])
    got = segment_hits_boxes(s, e, c - h, c + h)
    ts = np.linspace(0.0, 1.0, 4001)
    for p in range(e.shape[0]):
        pts = s + ts[:, None] * (e[p] - s)  # [T, 3]
        for f in range(c.shape[0]):
            margin = np.abs(pts - c[f]) - h[f]  # <= 0 on every axis: inside
            depth = margin.max(1).min()
            if abs(depth) < 2e-3 * (1 + np.linalg.norm(e[p] - s)):
                continue  # grazing: sampling cannot decide
            assert bool(got[p, f]) == bool(depth < 0)


def test_furniture_occludes_in_the_stand_in_and_walls_still_do(small_world: Path) -> None:
    """A cup behind the sofa, low, is hidden by the sofa from a low camera line; the same cup on
    the table in the open is not; the wall between the rooms still hides what is behind it."""
    import numpy as np

    from srp_kb.bench.search_envs import OccludingGeometricEnv
    from srp_kb.scene.catalog import get_catalog
    from srp_kb.scene.loader import load_scene, resolve_placements
    from srp_kb.tasks.search_setup import build_map

    cat = get_catalog()
    scene = resolve_placements(load_scene(small_world), np.random.default_rng(0))
    env = OccludingGeometricEnv(scene, cat, build_map(scene, cat), seed=0)
    sofa = env.ids.index("sofa")
    lo, hi = env._lo[list(env._occ).index(sofa)], env._hi[list(env._occ).index(sofa)]
    from srp_kb.bench.search_envs import segment_hits_boxes

    cam = np.array([6.5, 1.0, 1.43])
    behind = np.array([[6.5, 3.9, 0.1]])  # behind the sofa's back, near the floor
    assert segment_hits_boxes(cam, behind, lo[None], hi[None])[0, 0]
    # the objects observe() asks about: those within 6 m
    near = np.nonzero(np.linalg.norm(env.centre - cam, axis=1) < 6.0)[0]
    blocked = env._blocked(cam, near)
    assert not blocked[list(near).index(sofa)]  # never hidden by itself
    table = env.ids.index("table")
    cam2 = np.array([7.5, 0.5, 1.43])  # in the living room: the wall at x = 4 is between (door at y 1.4-2.8)
    near2 = np.nonzero(np.linalg.norm(env.centre - cam2, axis=1) < 6.0)[0]
    assert table in near2 and env._blocked(cam2, near2)[list(near2).index(table)]


def test_aliases_pair_mapped_names_with_the_worlds_ids(small_world: Path) -> None:
    """Landmarks pair with the nearest mapped object of their class (within 1 m), movers with the
    map's first track of their class; AliasKB answers in the world's ids."""
    from srp_kb.bench.search_familiar import AliasKB, aliases
    from srp_kb.kb.records import ObjectRecord, PairMemory
    from srp_kb.scene.loader import load_scene

    scene = load_scene(small_world)
    size = (0.1, 0.1, 0.1)
    rec = [ObjectRecord("table_2", "Table", (2.3, 2.1, 0, 0, 0, 0), size),
           ObjectRecord("table", "Table", (6.0, 0.5, 0, 0, 0, 0), size),
           ObjectRecord("cup", "Cup", (6.4, 3.3, 0.5, 0, 0, 0), size),
           ObjectRecord("cup_2", "Cup", (2.0, 2.0, 0.8, 0, 0, 0), size)]
    alias = aliases(scene, rec)
    # the table 4 m away is not this table; both cup tracks are the one cup; the sofa was not mapped
    assert alias == {"table": ["table_2"], "cup": ["cup", "cup_2"]}

    class Fake:
        def pair_memory(self, pairs):
            table = {("cup", "table_2"): PairMemory({"On": 3}), ("cup_2", "table_2"): PairMemory({"On": 1, "In": 1})}
            return {p: table.get(p, PairMemory()) for p in pairs}

        def objects(self):
            return rec

    view = AliasKB(Fake(), alias)
    mem = view.pair_memory([("cup", "table"), ("table", "cup")])
    assert mem[("cup", "table")].counts == {"On": 4, "In": 1} and mem[("table", "cup")].counts == {}
    assert [r.id for r in view.objects()] == ["table", "cup"]


def test_bench_glue_rows_ratio_and_notes(tmp_path: Path, monkeypatch) -> None:
    """``measure``: Table 5.1 per env with the sim / geometric ratio rows, the familiar rows over
    the mapped KB, the verdict notes (the searches themselves replaced by a fixed job runner)."""
    import srp_kb.bench.search as bench
    import srp_kb.bench.search_familiar as fam
    from srp_kb.bench.base import BenchOptions

    def jobs(jobs, progress, stage):
        # geometric: found in 10 views; sim: found in 5 (the trial's env is its 9th field)
        return [{"found": True, "views": 5 if j[8] == "sim" else 10, "time": 20.0, "path": 5.0, "spl": 0.5,
                 "select_ms": [10.0], "stop": "found"} for j in jobs]

    monkeypatch.setattr(bench, "_run_jobs", jobs)
    monkeypatch.setattr(bench, "belief_rate", lambda steps: 123.0)
    monkeypatch.setattr(fam, "mapped_memory", lambda folder, doc, visits, seed, progress: {
        "path": str(folder / "kb"), "alias": {}, "now": bench.NOW, "frames": 3, "relations": 4, "objects": 2,
        "wall_s": 1.0, "unmatched": ["dvd"]})
    sizes = bench.Sizes({"sim": 1, "geometric": 2}, {"geometric": 1}, visits=1, familiar_all=False)
    res = bench.measure(BenchOptions(quick=True, out_dir=tmp_path), lambda *a: None, sizes)
    ratio = [r for r in res.rows if r.get("env") == "sim / geometric"]
    assert len(ratio) == 15 and all(r["views"] == 0.5 and r["success"] == 1.0 for r in ratio)
    fam_rows = [r for r in res.rows if r["experiment"] == "5.11 lounge"]
    assert len(fam_rows) == 10 and {r["env"] for r in fam_rows} == {"geometric"}
    text = "\n".join(res.notes)
    assert "srp map` (1 visit(s)" in text and "not found by the map: dvd" in text
    assert "geometric Cup: IHS unknown success 1.0, views 10.0 vs UDS 10.0" in text and "NOT met" in text
    assert all(p.exists() for p in res.plots)
