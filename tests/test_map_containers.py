"""The mapping's container rules and the room outlines (round 9, 14m): generated containers of
random depth, generated room outlines, estimates that moved out of view."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap_rooms import inside_rooms, room_edges
from models.ctmap_types import MapObject
from srp_kb.kb.records import ObjectRecord
from srp_kb.tasks.mapping import MappingConfig, inner_floors, map_relations, publish

CAN = (0.066, 0.066, 0.122)


def _est(track: str, cls: str, pose: tuple, size: tuple, seen: tuple | None = "here") -> MapObject:
    seen_at = pose[:3] if seen == "here" else seen
    return MapObject(track, cls, {cls: 1.0}, pose, size, 0.6, 0.0, seen_at)


def _rec(oid: str, cls: str, pose: tuple, size: tuple) -> ObjectRecord:
    return ObjectRecord(oid, cls, pose, size, {cls: 1.0}, None, "ctmap", 0.9)


def test_inner_floors_follow_the_catalog() -> None:
    f = inner_floors({"Box", "Sink", "Cabinet"})
    assert abs(f["Box"] - 0.01) < 1e-9 and abs(f["Sink"] - 0.7) < 1e-9 and abs(f["Cabinet"] - 0.02) < 1e-9


@settings(max_examples=40, deadline=None)
@given(depth=st.floats(0.05, 0.9), wall=st.floats(0.0, 0.8), base=st.floats(0.0, 1.0),
       h=st.floats(0.01, 0.3), z_off=st.floats(-0.5, 0.5), yaw=st.floats(-3.1, 3.1),
       u=st.floats(-0.4, 0.4), v=st.floats(-0.4, 0.4))
def test_in_only_on_the_inner_floor_and_fewer_hits_only_over_the_rim(depth, wall, base, h, z_off, yaw, u, v) -> None:
    """A container of random height with its inner floor at a random height: an object is In
    it exactly where it rests on that floor within on_tol (not inside a solid base, not
    floating mid-height), and two detections publish it only if its top reaches the rim."""
    cfg = MappingConfig()
    height = wall + depth           # a base block of ``wall`` under a basin ``depth`` deep
    floor = wall
    size_c = (0.6, 0.5, height)
    c = (5.0, 2.0, base, 0.0, 0.0, yaw)
    cy, sy = math.cos(yaw), math.sin(yaw)
    x, y = 5.0 + cy * u * 0.6 - sy * v * 0.5, 2.0 + sy * u * 0.6 + cy * v * 0.5   # within the footprint
    size_o = (0.066, 0.066, h)
    z = base + floor + z_off
    if h > height - floor or z + h > base + height:      # only what fits below the rim is "In"
        return
    recs = [_rec("c", "Basin", c, size_c), _rec("o", "Coke", (x, y, z, 0, 0, 0), size_o)]
    obs = map_relations(recs, {"Basin"}, cfg, datetime.now(UTC), "v0", {"Basin": floor})
    got = {(a.subject, a.relation, a.object) for a in obs}
    rests = abs(z_off) <= cfg.on_tol
    assert (("o", "In", "c") in got) == rests
    ests = [_est("c", "Basin", c, size_c), _est("o", "Coke", (x, y, z, 0, 0, 0), size_o)]
    pub = publish(ests, [9, 2], cfg, frozenset({"Basin"}), {"Basin": floor})
    over_rim = z + h >= base + height - cfg.rim_tol
    assert pub == ([0, 1] if rests and over_rim else [0])
    assert publish(ests, [9, cfg.min_hits], cfg, frozenset({"Basin"}), {"Basin": floor}) == [0, 1]


def test_the_sink_base_is_no_inside() -> None:
    """The round-8 phantoms: a remote at z = 0 inside the sink's footprint (its solid base; the
    basin floor is at 0.7) is not In the sink, and two hits do not publish it."""
    cfg = MappingConfig()
    sink = (7.3, 0.4, 0.0, 0, 0, 0.0)
    remote = (7.25, 0.38, 0.0, 0, 0, 1.2)
    recs = [_rec("sink", "Sink", sink, (0.6, 0.5, 0.9)), _rec("tvremote", "TVRemote", remote, (0.17, 0.05, 0.02))]
    got = {(a.subject, a.relation, a.object) for a in map_relations(recs, {"Sink"}, cfg, datetime.now(UTC), "v0")}
    assert ("tvremote", "In", "sink") not in got
    ests = [_est("s", "Sink", sink, (0.6, 0.5, 0.9)), _est("r", "TVRemote", remote, (0.17, 0.05, 0.02))]
    assert publish(ests, [20, 2], cfg, frozenset({"Sink"})) == [0]
    # a coke on the basin floor (top 8 cm below the rim) needs the full count too
    coke = _est("k", "Coke", (7.3, 0.4, 0.7, 0, 0, 0), CAN)
    assert publish([ests[0], coke], [20, 2], cfg, frozenset({"Sink"})) == [0]
    assert publish([ests[0], coke], [20, cfg.min_hits], cfg, frozenset({"Sink"})) == [0, 1]


@settings(max_examples=40, deadline=None)
@given(dx=st.floats(-2.0, 2.0), dy=st.floats(-2.0, 2.0), dz=st.floats(-1.0, 1.0), size=st.floats(0.02, 1.5))
def test_an_estimate_is_published_only_where_it_was_seen(dx, dy, dz, size) -> None:
    """A track whose particles moved out of view (its estimate away from where it was last
    detected) is not published; one never detected is not either."""
    cfg = MappingConfig()
    pose = (1.0, 1.0, 0.5, 0, 0, 0)
    seen = (1.0 + dx, 1.0 + dy, 0.5 + dz)
    e = _est("t", "Coke", pose, (size, size, 0.1), seen)
    far = math.dist(pose[:3], seen) > cfg.seen_tol + 0.25 * size
    assert publish([e], [10], cfg) == ([] if far else [0])
    assert publish([_est("t", "Coke", pose, (size, size, 0.1), None)], [10], cfg) == []


def _polygon(draw_xy: list[tuple[float, float]], cx: float, cy: float) -> list[tuple[float, float]]:
    """A star-shaped polygon about (cx, cy): radii at increasing angles."""
    n = len(draw_xy)
    return [(cx + r * math.cos(2 * math.pi * (k + j) / n), cy + r * math.sin(2 * math.pi * (k + j) / n))
            for k, (r, j) in enumerate(draw_xy)]


@settings(max_examples=30, deadline=None)
@given(rooms=st.lists(st.tuples(st.lists(st.tuples(st.floats(0.5, 4.0), st.floats(0.0, 0.9)), min_size=3, max_size=9),
                                st.floats(-20, 20), st.floats(-20, 20)), min_size=1, max_size=4),
       pts=st.lists(st.tuples(st.floats(-30, 30), st.floats(-30, 30)), min_size=1, max_size=40))
def test_inside_rooms_matches_shapely(rooms, pts) -> None:
    """The vectorised crossing test agrees with shapely on generated room outlines."""
    from shapely.geometry import Point, Polygon

    polys = [_polygon(r, cx, cy) for r, cx, cy in rooms]
    got = inside_rooms(torch.tensor(pts, dtype=torch.float64).float(), room_edges(polys))
    shp = [Polygon(p) for p in polys]
    for k, (x, y) in enumerate(pts):
        p = Point(x, y)
        if any(s.exterior.distance(p) < 1e-3 for s in shp):
            continue  # on an edge: either answer
        assert bool(got[k]) == any(s.contains(p) for s in shp), (x, y)


def test_predictions_stay_in_the_rooms() -> None:
    """CT-Map with the room outlines: particles of an object never seen again that move out of
    view stay inside the rooms, and a particle outside is all but weightless."""
    from models.ctmap import ClassTable, CTMap, CTMapConfig
    from models.ctmap_potentials import CameraView
    from srp_kb.scene.catalog import get_catalog

    ct = ClassTable.from_catalog(get_catalog())
    m = CTMap(ct, CTMapConfig(num_particles=40, iterations_per_frame=1, sigma_pos=0.3, move_after_s=0.0), seed=3)
    m.set_rooms([[(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]])
    m.add_object(ct.index("Table"), torch.tensor([0.5, 1.5, 0.0, 0.0, 0.0, 0.0]), 0.0, spread=0.0)
    m.add_object(ct.index("Coke"), torch.tensor([0.1, 1.5, 0.74, 0.0, 0.0, 0.0]), 0.0, spread=0.0)
    K = torch.tensor([[100.0, 0, 80], [0, 100.0, 60], [0, 0, 1]])
    T = torch.eye(4)
    T[:3, 3] = torch.tensor([-50.0, -50.0, 1.0])  # looking away: everything out of view
    for k in range(6):
        view = CameraView(depth=torch.full((120, 160), float("inf")), K=K, T_world_cam=T, time=1000.0 * (k + 1))
        m.step(view, torch.zeros(0, 4), torch.zeros(0, len(ct.names)))
    assert bool(inside_rooms(m.pose[..., :2], m.rooms).all())
