"""Fast checks of ``srp map``'s pieces: the furniture fit, the relations of an estimated
map, what is published and how it is named (no simulator)."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap_furniture import fit_footprint, fit_furniture
from srp_kb.kb.records import ObjectRecord
from srp_kb.tasks.mapping import MappingConfig, Names, map_relations, publish


def _furniture_points(x: float, y: float, yaw: float, size: tuple[float, float, float], cam: tuple[float, float],
                      gen: torch.Generator) -> torch.Tensor:
    """Points a camera at ``cam`` (above the box) sees of it: its top and the (one or two)
    side faces that face the camera, 4 mm noise."""
    sx, sy, sz = size
    c, s = math.cos(yaw), math.sin(yaw)
    # the camera in the box frame
    dx, dy = cam[0] - x, cam[1] - y
    lc = torch.tensor([c * dx + s * dy, -s * dx + c * dy])
    n = 3000
    a = (torch.rand(n, generator=gen) - 0.5) * sx
    b = (torch.rand(n, generator=gen) - 0.5) * sy
    h = torch.rand(n, generator=gen) * sz
    local = [torch.stack([a, b, torch.full_like(a, sz)], -1)]  # a camera above sees all the top
    if lc[0] > 0.05 * sx:
        local.append(torch.stack([torch.full_like(b, sx / 2), b, h], -1))
    if lc[0] < -0.05 * sx:
        local.append(torch.stack([torch.full_like(b, -sx / 2), b, h], -1))
    if lc[1] > 0.05 * sy:
        local.append(torch.stack([a, torch.full_like(a, sy / 2), h], -1))
    if lc[1] < -0.05 * sy:
        local.append(torch.stack([a, torch.full_like(a, -sy / 2), h], -1))
    pts = torch.cat(local)
    world = torch.stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1], pts[:, 2]], -1)
    return world + 0.004 * torch.randn(world.shape, generator=gen)


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), yaw=st.floats(-math.pi, math.pi), bearing=st.floats(-math.pi, math.pi),
       seed=st.integers(0, 1000), sx=st.floats(1.0, 2.0), sy=st.floats(0.5, 0.9), sz=st.floats(0.4, 0.95))
def test_footprint_fit_recovers_pose(x, y, yaw, bearing, seed, sx, sy, sz) -> None:
    """From the top and the near faces of a box the fit puts the centre within 10 cm
    and the yaw within 6 degrees (mod pi: a box is symmetric)."""
    gen = torch.Generator().manual_seed(seed)
    cam = (x + 1.6 * math.cos(bearing), y + 1.6 * math.sin(bearing))
    pts = _furniture_points(x, y, yaw, (sx, sy, sz), cam, gen)
    fit = fit_footprint(pts, torch.tensor([sx, sy, sz]), torch.tensor(cam))
    assert fit is not None
    fx, fy, fyaw, score = fit
    assert math.hypot(fx - x, fy - y) < 0.10, (fx, fy, x, y)
    dyaw = abs(math.remainder(fyaw - yaw, math.pi))
    assert dyaw < math.radians(6), (fyaw, yaw)
    assert score > 0.9


def test_furniture_class_from_its_extent() -> None:
    """A 0.74 m top picks the table-sized class over a 0.45 m one, even against the belief."""
    gen = torch.Generator().manual_seed(0)
    pts = _furniture_points(1.0, 2.0, 0.3, (1.2, 0.8, 0.74), (1.0, 0.4), gen)
    sizes = torch.tensor([[1.2, 0.8, 0.74], [1.0, 0.5, 0.45]])
    res = fit_furniture(pts, torch.tensor([1.0, 0.4]), sizes, torch.tensor([0.3, 0.7]))
    assert res is not None and res[0] == 0


def _rec(oid: str, cls: str, pose: tuple, size: tuple) -> ObjectRecord:
    return ObjectRecord(oid, cls, pose, size, {cls: 1.0}, None, "ctmap", 0.9)


@settings(max_examples=20, deadline=None)
@given(dx=st.floats(-0.4, 0.4), dy=st.floats(-0.2, 0.2), dz=st.floats(-0.03, 0.03), yaw=st.floats(-3.1, 3.1))
def test_relations_of_an_estimated_map(dx, dy, dz, yaw) -> None:
    """A coke in a box on a counter, a cup beside the box: In + Contain, On + Support (box on
    counter, cup on counter, coke on counter through the box), Proximity between the cup and
    the box when they are close; noisy heights within the tolerance."""
    c, s = math.cos(yaw), math.sin(yaw)
    at = lambda a, b: (2.0 + c * a - s * b, 1.0 + s * a + c * b)  # noqa: E731
    bx, by = at(-0.4, 0.0)
    cx, cy = at(-0.25 + 0.0 * dx, 0.0)
    recs = [
        _rec("counter", "Counter", (2.0, 1.0, 0.0, 0, 0, yaw), (1.8, 0.6, 0.9)),
        _rec("box", "Box", (bx, by, 0.9 + dz, 0, 0, yaw), (0.3, 0.2, 0.12)),
        _rec("coke", "Coke", (bx + 0.02, by, 0.91 + dz, 0, 0, 0), (0.066, 0.066, 0.122)),
        _rec("cup", "Cup", (*at(0.3 + 0.5 * dx, 0.5 * dy), 0.9 - dz, 0, 0, 0), (0.08, 0.08, 0.1)),
    ]
    del cx, cy
    obs = map_relations(recs, {"Box"}, MappingConfig(), datetime.now(UTC), "v0")
    got = {(o.subject, o.relation, o.object) for o in obs}
    for t in [("coke", "In", "box"), ("box", "Contain", "coke"), ("box", "On", "counter"), ("counter", "Support", "box"),
              ("cup", "On", "counter"), ("coke", "On", "counter")]:
        assert t in got, t
    assert ("counter", "On", "box") not in got and ("cup", "In", "box") not in got
    assert all(o.time.tzinfo is not None and o.visit == "v0" and o.source == "ctmap" for o in obs)
    # every observation comes with its inverse
    inv = {"In": "Contain", "Contain": "In", "On": "Support", "Support": "On", "Proximity": "Proximity"}
    assert {(b, inv[r], a) for a, r, b in got} == got


def test_publish_and_names() -> None:
    from models.ctmap_types import MapObject

    def est(track, cls, x, existence=0.8):
        return MapObject(track, cls, {cls: 1.0}, (x, 0.0, 0.0, 0.0, 0.0, 0.0), (0.1, 0.1, 0.1), existence, 0.0, (x, 0.0, 0.0))

    ests = [est("t0", "Cup", 0.0), est("t1", "Cup", 0.02), est("t2", "Cup", 1.0), est("t3", "Fork", 2.0, 0.1),
            est("t4", "Milk", 3.0)]
    hits = [10, 4, 5, 9, 1]
    assert publish(ests, hits, MappingConfig()) == [0, 2]   # t1 duplicates t0, t3 rarely seen, t4 once
    names = Names()
    assert [names.name(t, "Cup") for t in ("t0", "t2", "t0")] == ["cup", "cup_2", "cup"]


def test_an_object_inside_a_published_container_needs_fewer_detections() -> None:
    """A coke seen twice over the walls of a published box is published; the same coke beside
    the box, or in a box that is not published, is not."""
    from models.ctmap_types import MapObject

    def est(track, cls, x, size, z=0.9):
        return MapObject(track, cls, {cls: 1.0}, (x, 0.0, z, 0.0, 0.0, 0.0), size, 0.6, 0.0, (x, 0.0, z))

    box, can = (0.3, 0.2, 0.12), (0.066, 0.066, 0.122)
    ests = [est("b", "Box", 0.0, box), est("in", "Coke", 0.05, can, 0.91), est("out", "Coke", 0.6, can)]
    assert publish(ests, [8, 2, 2], MappingConfig(), frozenset({"Box"})) == [0, 1]
    assert publish(ests, [2, 2, 2], MappingConfig(), frozenset({"Box"})) == []
    assert publish(ests, [8, 2, 2], MappingConfig()) == [0]


@settings(max_examples=60, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.1, 3.1), st.floats(0.0, 1.2), st.floats(-3.1, 3.1), st.floats(0.0, 1.0))
def test_nothing_on_the_floor_is_published_where_the_robot_stood(x, yaw, dist, bearing, z) -> None:
    """A coffee table's track (1.0 x 0.6 m) whose footprint reaches within ``stand_radius`` of a
    place the robot's base stood is not published when it stands on the floor, and is when it
    is clear of every stand; a track higher up (``stand_height`` or more: on a table beside the
    robot) is published either way, and so is every track without stands."""
    from shapely.geometry import Point

    from models.ctmap_types import MapObject
    from srp_kb.tasks.map_publish import _footprint_of

    cfg = MappingConfig()
    e = MapObject("t", "CoffeeTable", {"CoffeeTable": 1.0}, (x, 1.0, z, 0.0, 0.0, yaw), (1.0, 0.6, 0.45), 0.8, 0.0,
                  (x, 1.0, z))
    stand = (x + dist * math.cos(bearing), 1.0 + dist * math.sin(bearing))
    gap = _footprint_of(e).distance(Point(*stand))
    want = [0] if (z >= cfg.stand_height or gap >= cfg.stand_radius) else []
    assert publish([e], [10], cfg, stands=[stand]) == want
    assert publish([e], [10], cfg) == [0]
    assert publish([e], [10], MappingConfig(stand_radius=0.0), stands=[stand]) == [0]


def test_learnt_affinity_follows_co_occurrence() -> None:
    """Classes seen together in past visits gain affinity over the prior, others keep it;
    no row is all zero (the DVD alone in its category)."""
    from models.ctmap_context import learnt_affinity
    from models.ctmap_types import ClassTable
    from srp_kb.scene.catalog import get_catalog

    ct = ClassTable.from_catalog(get_catalog())
    assert bool((ct.affinity.sum(-1) > 0).all())
    names = ct.names
    pairs = [("Coke", "Popcorn", f"v{k}") for k in range(8)] + [("Sprite", "Cup", f"v{k}") for k in range(8)]
    A = learnt_affinity(names, ct.affinity, pairs)
    i = {n: k for k, n in enumerate(names)}
    assert A[i["Coke"], i["Popcorn"]] > ct.affinity[i["Coke"], i["Popcorn"]] + 0.2
    assert A[i["Coke"], i["Popcorn"]] > A[i["Sprite"], i["Popcorn"]]
    assert torch.allclose(A, A.T)
    assert bool((A.sum(-1) > 0).all()) and float(A[i["DVD"]].max()) > 0
    assert torch.allclose(learnt_affinity(names, ct.affinity, []), ct.affinity)


def test_learnt_affinity_keeps_the_seeds_self_pairs() -> None:
    """Hypothesis: over random co-occurrence histories (duplicates of one class among them), every
    class keeps its ontology affinity with itself (seed 4.3.3: a same-category pair co-occurs
    most), off-diagonal entries follow the counts, all in [0, 1] and symmetric."""
    from models.ctmap_context import learnt_affinity
    from models.ctmap_types import ClassTable
    from srp_kb.scene.catalog import get_catalog

    ct = ClassTable.from_catalog(get_catalog())
    names = ct.names

    @settings(max_examples=25, deadline=None)
    @given(st.lists(st.tuples(st.sampled_from(names), st.sampled_from(names), st.integers(0, 9)), max_size=60))
    def check(hist: list[tuple[str, str, int]]) -> None:
        A = learnt_affinity(names, ct.affinity, [(a, b, f"v{v}") for a, b, v in hist])
        assert torch.allclose(A, A.T) and float(A.min()) >= 0.0 and float(A.max()) <= 1.0
        assert torch.allclose(A.diagonal(), ct.affinity.diagonal().clamp(min=0.1))
        # a pair seen related in more visits never has less affinity than with fewer
        i = {n: k for k, n in enumerate(names)}
        a, b = "Coke", "Popcorn"
        more = learnt_affinity(names, ct.affinity, [(x, y, f"v{v}") for x, y, v in hist] + [(a, b, "extra")])
        assert float(more[i[a], i[b]]) >= float(A[i[a], i[b]]) - 1e-6 or float(more[i[a], i[b]]) >= 1.0 - 1e-6 \
            or float(A[i[a], i[b]]) <= 0.05 + 1e-6

    check()


def test_learnt_affinity_unseen_class_loses_to_seen_ones() -> None:
    """Hypothesis: over random co-occurrence histories, a class no visit showed never gets
    more affinity with a seen class than the prior gave it, and ends below a pair that
    co-occurred in every visit (the Spoon, never seen, must not out-score the Fork beside a
    Knife); with equal counts the rule is (n_ab + k A0) / (n + k)."""
    from models.ctmap_context import learnt_affinity
    from models.ctmap_types import ClassTable
    from srp_kb.scene.catalog import get_catalog

    ct = ClassTable.from_catalog(get_catalog())
    names = ct.names
    i = {n: k for k, n in enumerate(names)}
    seen = [n for n in names if n != "Spoon"]

    @settings(max_examples=25, deadline=None)
    @given(st.lists(st.tuples(st.sampled_from(seen), st.sampled_from(seen)), min_size=1, max_size=40),
           st.integers(1, 12))
    def check(extra: list[tuple[str, str]], n: int) -> None:
        pairs = [("Fork", "Knife", f"v{k}") for k in range(n)]
        pairs += [(a, b, f"w{k}") for k, (a, b) in enumerate(extra)]
        A = learnt_affinity(names, ct.affinity, pairs)
        assert torch.allclose(A, A.T)
        for c in seen:
            assert float(A[i["Spoon"], i[c]]) <= float(ct.affinity[i["Spoon"], i[c]]) + 1e-6 or \
                float(A[i["Spoon"], i[c]]) <= 0.05 + 1e-6  # the floor of ensure_rows
        if not any("Fork" in p or "Knife" in p for p in extra):
            expect = (n + 3.0 * float(ct.affinity[i["Fork"], i["Knife"]])) / (n + 3.0)
            assert abs(float(A[i["Fork"], i["Knife"]]) - min(1.0, expect)) < 1e-5
            assert float(A[i["Fork"], i["Knife"]]) > float(A[i["Spoon"], i["Knife"]])

    check()


def test_benchmark_sequences_skip_rejected_layouts() -> None:
    """Hypothesis over bench seeds: ``benchmark_sequences`` returns as many sequences as asked, from
    increasing generator seeds after ``seed * 1000``, skipping layouts the loader rejects (``--seed 1``:
    seq_1000's coffee machine and laptop interpenetrate)."""
    from srp_kb.bench.sequences import benchmark_sequences

    @settings(max_examples=4, deadline=None)
    @given(st.integers(0, 30), st.integers(1, 3))
    def check(seed: int, count: int) -> None:
        seqs = benchmark_sequences(count, seed, 2)
        numbers = [int(s.name.split("_")[1]) for s in seqs]
        assert len(seqs) == count and numbers == sorted(set(numbers)) and numbers[0] >= seed * 1000

    check()
    assert [s.name for s in benchmark_sequences(1, 1, 2)] != ["seq_1000"]
