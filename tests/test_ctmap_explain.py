"""CT-Map's explained rays (models.ctmap_explain, seed 4.3.2 / eq. 4.6), the association's visible
part (models.ctmap_tracks.associate) and sunk particles (models.ctmap_potentials.physical_log_potential).

Generated scenes: an open box (the catalog's Box: a floor and four walls) on a counter block, a
coke standing on the box's inner floor at a generated spot, seen over the rim from a generated
bearing, distance and height (depth rendered by tests/test_ctmap.py's box ray caster, the walls
as five boxes); the detection is the box of the coke's visible pixels, as the simulated detector
reports it.
"""

from __future__ import annotations

import math

import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from models.ctmap import ClassTable, CTMapConfig
from models.ctmap_explain import holders
from models.ctmap_filter import measurement
from models.ctmap_potentials import CameraView, physical_log_potential, project_boxes
from models.ctmap_render import visible_boxes
from models.ctmap_tracks import associate, iou
from srp_kb.scene.catalog import get_catalog
from tests.test_ctmap import _K, _look_at, _render

_CLASSES: list[ClassTable] = []
COUNTER_TOP = 0.9
VIS_GRID = 12  # the visible-part association's grid where it is on (off by default since round 11)


def _table() -> ClassTable:
    if not _CLASSES:
        _CLASSES.append(ClassTable.from_catalog(get_catalog()))  # with parts: the box is its walls
    return _CLASSES[0]


def _box_parts(pose: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """The catalog's Box parts as world boxes (pose of the bottom centre, size)."""
    cy, sy = math.cos(float(pose[5])), math.sin(float(pose[5]))
    out = []
    for p in get_catalog().shape_parts("Box"):
        cx, cyy, cz = p.centre
        hx, hy, hz = p.half_extents
        x = float(pose[0]) + cy * cx - sy * cyy
        y = float(pose[1]) + sy * cx + cy * cyy
        out.append((torch.tensor([x, y, float(pose[2]) + cz - hz, 0.0, 0.0, float(pose[5]) + p.yaw]),
                    torch.tensor([2 * hx, 2 * hy, 2 * hz])))
    return out


def _scene(yaw: float, u: float, v: float, bearing: float, dist: float, height: float):
    """(view, box pose, coke pose, detection box or None, camera eye)."""
    ct = _table()
    box = torch.tensor([0.0, 0.0, COUNTER_TOP, 0.0, 0.0, yaw])
    bs, cs = ct.size[ct.index("Box")], ct.size[ct.index("Coke")]
    floor = float(ct.floor_of(torch.tensor([ct.index("Box")]))[0])
    # the coke's centre within the inner floor (walls 1 cm thick)
    ox, oy = u * (float(bs[0]) / 2 - 0.01 - float(cs[0]) / 2), v * (float(bs[1]) / 2 - 0.01 - float(cs[1]) / 2)
    coke = torch.tensor([math.cos(yaw) * ox - math.sin(yaw) * oy, math.sin(yaw) * ox + math.cos(yaw) * oy,
                         COUNTER_TOP + floor, 0.0, 0.0, 0.0])
    eye = [dist * math.cos(bearing), dist * math.sin(bearing), height]
    T = _look_at(eye, [0.0, 0.0, COUNTER_TOP + 0.06])
    K = _K()
    counter = (torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, yaw]), torch.tensor([0.9, 0.6, COUNTER_TOP]))
    scene = [counter, *_box_parts(box)]
    without = _render(scene, K, T)
    depth = _render([*scene, (coke, cs)], K, T)
    mine = torch.nonzero(depth < without - 1e-4)
    det = None
    if mine.shape[0] >= 12:
        det = torch.tensor([[float(mine[:, 1].min()), float(mine[:, 0].min()),
                             float(mine[:, 1].max()) + 1, float(mine[:, 0].max()) + 1]])
    return CameraView(depth, K, T, 0.0).with_floor(), box, coke, det, eye


boxes_seen = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-3.1, 3.1),
                       st.floats(1.0, 1.6), st.floats(1.35, 1.6))


def _at_front_wall(box: torch.Tensor, coke: torch.Tensor, eye: list[float]) -> torch.Tensor:
    """The coke moved, in the box's frame, along the box's axis that faces the camera most, until
    its side is flush with the outer face of that wall (it coincides with the wall as seen)."""
    ct = _table()
    bs, r = ct.size[ct.index("Box")], float(ct.size[ct.index("Coke")][0]) / 2
    cy, sy = math.cos(float(box[5])), math.sin(float(box[5]))
    ex, ey = eye[0] - float(box[0]), eye[1] - float(box[1])
    lx, ly = cy * ex + sy * ey, -sy * ex + cy * ey  # the camera in the box's frame
    dx, dy = float(coke[0] - box[0]), float(coke[1] - box[1])
    cx, cyy = cy * dx + sy * dy, -sy * dx + cy * dy
    if abs(lx) / float(bs[0]) > abs(ly) / float(bs[1]):
        cx = math.copysign(float(bs[0]) / 2 - r, lx)
    else:
        cyy = math.copysign(float(bs[1]) / 2 - r, ly)
    out = coke.clone()
    out[0], out[1] = float(box[0]) + cy * cx - sy * cyy, float(box[1]) + sy * cx + cy * cyy
    return out


def _undetected(pose: torch.Tensor, view: CameraView, box: torch.Tensor, explain: bool) -> torch.Tensor:
    """``log phi_m`` of coke hypotheses [1, P, 6] in a frame without detections, the box as the coke's holder or not."""
    ct = _table()
    c_coke, c_box = ct.index("Coke"), ct.index("Box")
    P = pose.shape[1]
    held = (torch.tensor([explain]), box[None], torch.tensor([c_box])) if explain else None
    return measurement(CTMapConfig(), ct, view, pose, torch.full((1, P), c_coke), torch.zeros(0, 4),
                       torch.zeros(0, len(ct.names)), torch.zeros(1, 0, dtype=torch.bool), held)[0]


@settings(max_examples=25, deadline=None)
@given(boxes_seen)
def test_an_undetected_can_in_a_box_stays_in_not_in_the_wall(sc) -> None:
    """Not detected in a frame, a can in a box seen over the rim is weighed more at its place than
    coinciding with the box's wall that faces the camera (there it would be in full view, missed,
    and the wall's pixels are the box's, not evidence for the can)."""
    view, box, coke, det, eye = _scene(*sc)
    assume(det is not None)
    wall = _at_front_wall(box, coke, eye)
    assume(float((wall[:2] - coke[:2]).norm()) > 0.03)
    w = _undetected(torch.stack([coke, wall])[None], view, box, explain=True)
    assert float(w[0]) > float(w[1])


def test_the_wall_outweighs_the_can_without_its_container() -> None:
    """The regression the explained rays fix (the unseen house's coke, round 11): without the box
    as the can's known background, the wall hypothesis wins the undetected frame."""
    view, box, coke, det, eye = _scene(0.43, 0.02, -0.38, -0.89, 1.5, 1.41)
    assert det is not None
    wall = _at_front_wall(box, coke, eye)
    plain = _undetected(torch.stack([coke, wall])[None], view, box, explain=False)
    held = _undetected(torch.stack([coke, wall])[None], view, box, explain=True)
    assert float(plain[1]) > float(plain[0])
    assert float(held[0]) > float(held[1])


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.0, 0.3), st.integers(0, 8))
def test_holders_are_confirmed_containers_around_an_object(yaw, u, v, out, hits) -> None:
    """A coke's holder is the box whose footprint holds its centre and whose height holds its
    bottom, once the box is confirmed (``hits >= min_hits``); outside the footprint, or from a
    box not yet confirmed, none; the box and the counter (supports) have none."""
    ct = _table()
    c_box, c_coke, c_counter = ct.index("Box"), ct.index("Coke"), ct.index("Counter")
    bs = ct.size[c_box]
    lx, ly = u * float(bs[0]) / 2 * 0.95, v * float(bs[1]) / 2 * 0.95
    lx += math.copysign(out, lx) if out > 0.02 else 0.0
    x, y = math.cos(yaw) * lx - math.sin(yaw) * ly, math.sin(yaw) * lx + math.cos(yaw) * ly
    pose = torch.tensor([[0.0, 0.0, COUNTER_TOP, 0.0, 0.0, yaw], [x, y, COUNTER_TOP + 0.01, 0.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 0.0, 0.0, yaw]])
    cls = torch.tensor([c_box, c_coke, c_counter])
    got = holders(pose, cls, torch.tensor([float(hits), 5.0, 9.0]), ct, 3)
    inside = abs(lx) <= float(bs[0]) / 2 and abs(ly) <= float(bs[1]) / 2
    assert int(got[1]) == (0 if inside and hits >= 3 else -1)
    assert int(got[0]) == -1 and int(got[2]) == -1


def _associated(coke: torch.Tensor, view: CameraView, det: torch.Tensor, grid: int) -> bool:
    ct = _table()
    c_coke = ct.index("Coke")
    scores = torch.zeros(1, len(ct.names))
    scores[0, c_coke] = 1.0
    pose, cls, logw = coke.expand(1, 4, 6), torch.full((1, 4), c_coke), torch.zeros(1, 4)
    got, _, _ = associate(pose, cls, logw, ct, view, det, scores, CTMapConfig(assoc_visible_grid=grid))
    return bool(got[0, 0])


@settings(max_examples=25, deadline=None)
@given(boxes_seen)
def test_association_compares_the_visible_part(sc) -> None:
    """A can standing in a box, seen over the rim: its detection (the top above the rim) matches
    the visible part of the can's box at least as well as its full projection; the can's track
    takes it where either overlaps by ``assoc_iou``, without the visible part only by the full box."""
    view, box, coke, det, eye = _scene(*sc)
    assume(det is not None)
    ct = _table()
    c_coke = ct.index("Coke")
    cfg = CTMapConfig()
    full, _ = project_boxes(coke[None], ct.size[c_coke][None], view)
    seen = visible_boxes(coke[None], torch.tensor([c_coke]), full, view, VIS_GRID, ct)
    i_seen, i_full = float(iou(seen, det)[0, 0]), float(iou(full, det)[0, 0])
    assert i_seen >= i_full - 1e-6
    assert _associated(coke, view, det, VIS_GRID) == (max(i_seen, i_full) > cfg.assoc_iou)
    assert _associated(coke, view, det, 0) == (i_full > cfg.assoc_iou)


def test_a_can_estimated_low_in_its_box_still_takes_its_detection() -> None:
    """The filter's estimate 3 cm under the can: its full box overlaps the detection by far less
    than ``assoc_iou``, its visible part by more."""
    view, box, coke, det, eye = _scene(0.3, 0.0, 0.0, 0.5, 1.3, 1.35)
    assert det is not None
    low = coke.clone()
    low[2] -= 0.03
    assert _associated(low, view, det, VIS_GRID)
    assert not _associated(low, view, det, 0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.04, 0.2), st.floats(-0.3, 0.3))
def test_a_can_sunk_into_a_mapped_counter_pays_the_whole_gap(depth, x) -> None:
    """A coke particle whose bottom is ``depth`` under a mapped counter's top (and its top above it)
    pays the floating Gaussian of the whole gap with ``own_support``, the capped one without."""
    ct = _table()
    c_coke, c_counter = ct.index("Coke"), ct.index("Counter")
    cfg = CTMapConfig()
    pose = torch.tensor([[[x, 0.0, COUNTER_TOP - depth, 0.0, 0.0, 0.0]]])
    size = ct.size[torch.tensor([[c_coke]])]
    assume(float(size[0, 0, 2]) > depth)
    nb_pose = torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    args = (pose, size, nb_pose, ct.size[torch.tensor([c_counter])], torch.ones(1, 1, dtype=torch.bool),
            torch.tensor([False]), cfg.sigma_float, cfg.cap_float, 0.0)
    capped = physical_log_potential(*args)
    whole = physical_log_potential(*args, own_support=torch.tensor([[False]]))
    assert float(capped[0, 0]) >= -0.5 * (cfg.cap_float / cfg.sigma_float) ** 2 - 1e-5
    assert abs(float(whole[0, 0]) + 0.5 * (depth / cfg.sigma_float) ** 2) < 1e-3 * (depth / cfg.sigma_float) ** 2
