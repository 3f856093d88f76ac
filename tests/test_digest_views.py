"""An elongated object's pose refined over every view (models.digest_views): synthetic depth
frames of a knife, fork or spoon on a table from two or three head-camera viewpoints (rendered
with the DIGEST renderer itself, no simulator), a one-view estimate whose yaw is off by up to
90 degrees and a centimetre off in the plane; the refined yaw is within 10 degrees of the
truth (mod a half turn: the models are symmetric so), never less likely over the views."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

TABLE_TOP = 0.74
W, H = 320, 240


def _intrinsics():
    f = W / 2 / math.tan(math.radians(30.0))
    return SimpleNamespace(width=W, height=H, fx=f, fy=f, cx=W / 2, cy=H / 2 - 1)


def _look_at(eye, target):
    """4x4 camera-to-world of the optical frame (z forward, x right, y down)."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


def _table():
    return SimpleNamespace(cls="Table", pose=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), size=(1.2, 0.8, TABLE_TOP))


def _frames(obj, eyes):
    """Depth images (inf where not rendered) with the table and the object rendered at every
    pixel of the object's box grown by 8 cm (all the refinement reads)."""
    from models.digest_refine import box_of_pose
    from models.pose_metrics import object_model
    from models.render import DepthRenderer

    out = []
    for eye in eyes:
        T = _look_at(eye, (obj.pose[0], obj.pose[1], TABLE_TOP))
        K = _intrinsics()
        u0, v0, u1, v1 = (int(round(b)) for b in box_of_pose(obj.pose, obj.size, K, T, margin=0.08))
        r = DepthRenderer(K, T)
        rays = r.rays((u0, v0, u1 + 1, v1 + 1), (v1 + 1 - v0, u1 + 1 - u0))
        scene = [(r.primitives(object_model(o.cls, tuple(o.size)).parts), o.pose) for o in (_table(), obj)]
        depth = np.full((H, W), np.inf, dtype=np.float32)
        depth[v0:v1 + 1, u0:u1 + 1] = r.render_scene(scene, rays).numpy().reshape(v1 + 1 - v0, u1 + 1 - u0)
        out.append(SimpleNamespace(depth=depth, intrinsics=K, T_world_cam=T))
    return out


def _half_turn_error(a, b):
    return abs(math.remainder(a - b, math.pi))


@given(st.sampled_from(["Knife", "Fork", "Spoon"]), st.floats(-0.2, 0.2), st.floats(-0.15, 0.15),
       st.floats(-math.pi, math.pi), st.floats(math.radians(25), math.radians(90)), st.sampled_from([-1, 1]),
       st.floats(-0.008, 0.008), st.floats(-0.008, 0.008), st.integers(2, 3), st.floats(-0.4, 0.4))
@settings(max_examples=8, deadline=None)
@example("Knife", 0.05, 0.1, 2.51, math.radians(55), -1, 0.0, 0.0, 2, 0.0)   # gen_1's knife, 55 deg off
@example("Knife", 0.0, 0.125, 2.875, 0.5, -1, 0.0078125, -0.00390625, 2, 0.0)  # 1.8 cm off, along the blade
def test_a_one_view_yaw_error_is_undone_over_the_views(cls, x, y, yaw, err, sign, dx, dy, n_views, spread):
    from models.digest import DigestConfig
    from models.digest_views import (
        ViewRefineConfig,
        _grid,
        _view_consts,
        refine_over_views,
        views_log_weight,
    )
    from models.pose_metrics import object_model

    size = tuple(float(v) for v in object_model(cls).size)
    truth = SimpleNamespace(cls=cls, pose=(x, y, TABLE_TOP, 0.0, 0.0, yaw), size=size)
    # the head camera 1.1 m back from the table's edge, 0.5 m above its top, at stands along the side
    eyes = [(-1.0, s, TABLE_TOP + 0.55) for s in np.linspace(-0.45 + spread, 0.45 + spread, n_views)]
    frames = _frames(truth, eyes)
    guess = (x + dx, y + dy, TABLE_TOP, 0.0, 0.0, yaw + sign * err)
    digest = DigestConfig()
    pose, seen, gain = refine_over_views(frames, cls, guess, size, [_table()], digest)
    assert seen == n_views
    assert _half_turn_error(pose[5], yaw) < math.radians(10.0), (pose, yaw)
    # across its long axis depth fixes a thin object to 1.5 cm; along it the rays see only its two ends
    ex, ey = pose[0] - x, pose[1] - y
    along, across = ex * math.cos(yaw) + ey * math.sin(yaw), -ex * math.sin(yaw) + ey * math.cos(yaw)
    assert abs(across) < 0.015 and abs(along) < 0.025, (along, across)
    assert pose[2] == TABLE_TOP and gain >= 0.0
    cfg = ViewRefineConfig()
    consts = _view_consts(frames, cls, guess, size, [_table()], digest, cfg)
    h = size[2]
    before, after = views_log_weight(consts, _grid(guess, h, 0.0, np.zeros(1))[:1]), \
        views_log_weight(consts, _grid(pose, h, 0.0, np.zeros(1))[:1])
    assert after[0] >= before[0]


@given(st.floats(-math.pi, math.pi))
@settings(max_examples=5, deadline=None)
def test_only_elongated_footprints_are_refined_and_one_view_keeps_the_estimate(yaw):
    from models.digest import DigestConfig
    from models.digest_views import elongated, footprint_aspect, refine_over_views
    from models.pose_metrics import object_model

    for cls in ("Knife", "Fork", "Spoon"):
        assert elongated((0, 0, 0, 0, 0, yaw), object_model(cls).size)
    for cls in ("Cup", "Bowl", "Plate", "Tray"):
        assert not elongated((0, 0, 0, 0, 0, yaw), object_model(cls).size)
    # a box lying on its side: the footprint is the two horizontal axes
    assert math.isclose(footprint_aspect((0, 0, 0, math.pi / 2, 0, yaw), (0.19, 0.07, 0.27)), 0.27 / 0.19)
    size = object_model("Knife").size
    truth = SimpleNamespace(cls="Knife", pose=(0.0, 0.0, TABLE_TOP, 0.0, 0.0, yaw), size=size)
    frames = _frames(truth, [(-1.0, 0.0, TABLE_TOP + 0.55)])
    guess = (0.0, 0.0, TABLE_TOP, 0.0, 0.0, yaw + 1.0)
    pose, seen, gain = refine_over_views(frames, "Knife", guess, size, [_table()], DigestConfig())
    assert seen == 1 and pose == guess and gain == 0.0


@given(st.floats(-0.15, 0.15), st.floats(-0.1, 0.1), st.floats(-math.pi, math.pi), st.floats(0.06, 0.12),
       st.floats(-math.pi, math.pi), st.sampled_from([-1, 1]), st.integers(2, 3))
@settings(max_examples=6, deadline=None)
def test_the_view_estimate_that_explains_every_frame_is_chosen(x, y, yaw, off, direction, order, n_views):
    """A plate seen from two or three stands; one view's estimate lies 6-12 cm off (a plate
    fitted on the tray beside it, the more likely in its own box): the estimate that explains
    all frames is chosen, whichever comes first."""
    from models.digest import DigestConfig
    from models.digest_views import choose_over_views
    from models.pose_metrics import object_model

    size = tuple(float(v) for v in object_model("Plate").size)
    truth = SimpleNamespace(cls="Plate", pose=(x, y, TABLE_TOP, 0.0, 0.0, yaw), size=size)
    frames = _frames(truth, [(-1.0, s, TABLE_TOP + 0.55) for s in np.linspace(-0.45, 0.45, n_views)])
    wrong = (x + off * math.cos(direction), y + off * math.sin(direction), TABLE_TOP, 0.0, 0.0, yaw + 0.3)
    poses = [wrong, truth.pose][::order]
    best, scores = choose_over_views(frames, "Plate", size, poses, [_table()], DigestConfig())
    assert poses[best] == truth.pose and np.isfinite(scores).all()


@given(st.floats(-math.pi, math.pi), st.floats(-0.06, 0.06), st.floats(-0.04, 0.04))
@settings(max_examples=30, deadline=None)
def test_poses_that_cut_into_another_object_are_counted(yaw, dx, dy):
    """A knife resting on a tray's floor inside its rims cuts into nothing; through a rim, or
    lying across a bowl's walls at their height, it does (two bodies do not share a volume)."""
    from models.digest_views import penetrations
    from models.pose_metrics import object_model

    knife = tuple(float(v) for v in object_model("Knife").size)
    tray = SimpleNamespace(cls="Tray", pose=(0.0, 0.0, TABLE_TOP, 0.0, 0.0, 0.0), size=object_model("Tray").size)
    floor_top = TABLE_TOP + 0.008
    inside = np.array([[dx, dy, floor_top, 0.0, 0.0, 0.0], [dx, dy, floor_top, 0.0, 0.0, yaw]])
    assert (penetrations(inside[:1], "Knife", knife, [tray]) == 0).all()
    across = np.array([[0.2, dy, floor_top, 0.0, 0.0, 0.0]])          # over the +x rim (x 0.215..0.225)
    assert penetrations(across, "Knife", knife, [tray])[0] >= 1
    bowl = SimpleNamespace(cls="Bowl", pose=(0.0, 0.0, TABLE_TOP, 0.0, 0.0, 0.0), size=object_model("Bowl").size)
    through = np.array([[0.0, 0.0, TABLE_TOP + 0.02, 0.0, 0.0, yaw]])  # 20 cm long, at the walls' height
    away = np.array([[0.3, 0.3, TABLE_TOP, 0.0, 0.0, yaw]])
    assert penetrations(through, "Knife", knife, [bowl])[0] >= 1
    assert penetrations(away, "Knife", knife, [bowl, tray])[0] == 0
