"""Naming merged DIGEST estimates after the manifest (srp_kb.tasks.perception_naming), no true
pose read: the class belief of all merged views, not one view's or the majority's label,
names an object, so a cup most views call a mug (the kinect detector's persistent confusion)
is the cup, and a loofah never labelled a loofah is still found; false positives go to
"none"; same-class ids follow memory, then a fixed geometric order."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from srp_kb.scene.graph import ObjectState

#: (true class, look-alike the detector calls it), with the model sizes
PAIRS = [("Cup", "Mug"), ("Loofah", "Bowl"), ("Milk", "Shampoo"), ("Spoon", "Fork"), ("Coke", "Sprite")]


def _size(cls):
    from models.pose_metrics import object_model

    return tuple(float(v) for v in object_model(cls).size)


def _est(cls, xy, yaw, belief, lik):
    from models.digest import EstimatedObject

    return EstimatedObject(cls.lower(), cls, (xy[0], xy[1], 0.74, 0.0, 0.0, yaw), _size(cls), belief, lik, 0,
                           (0, 0, 1, 1))


def _name(estimates, objects):
    from srp_kb.tasks.perception_digest import _model_size, merge_groups
    from srp_kb.tasks.perception_naming import as_class, name_estimates

    merged, groups = merge_groups(estimates, 0.06)
    names = name_estimates(groups, merged, [(o.id, o.cls) for o in objects])
    return {sid: as_class(merged[i], groups[i], next(o.cls for o in objects if o.id == sid), _model_size)
            for i, sid in names.items()}


@given(st.sampled_from(PAIRS), st.floats(-0.5, 0.5), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi),
       st.lists(st.tuples(st.floats(-0.005, 0.005), st.floats(-0.005, 0.005), st.floats(0.05, 0.3),
                          st.floats(0.6, 0.95), st.floats(-4.0, -0.5)), min_size=1, max_size=5),
       st.floats(0.6, 0.9), st.floats(0.1, 0.19), st.floats(-math.pi, math.pi))
@settings(max_examples=60, deadline=None)
def test_a_look_alike_majority_label_does_not_lose_the_object(pair, x, y, yaw, confused, good_score, decoy_d,
                                                              decoy_dir):
    """One to five views label the object its look-alike (giving its class 5-30%), one view
    labels it rightly; a bad fit of the right class, seen in one view, lies 10-19 cm away (a
    cup fitted on the box beside it). The manifest has no object of the look-alike class:
    the object seen in every view is named, with its class, its model's size and the right
    view's pose; the one-view decoy is a false positive."""
    true, alike = pair
    views = [_est(alike, (x + dx, y + dy), yaw, {alike: s, true: b}, lik) for dx, dy, b, s, lik in confused]
    right = _est(true, (x, y), yaw, {true: good_score, alike: 0.1}, -3.0)
    decoy = _est(true, (x + decoy_d * math.cos(decoy_dir), y + decoy_d * math.sin(decoy_dir)), yaw,
                 {true: 0.85, alike: 0.08}, -5.5)
    obj = ObjectState("it", true, (x, y, 0.74, 0.0, 0.0, yaw), _size(true))
    named = _name([*views, right, decoy], [obj])
    assert set(named) == {"it"}
    assert named["it"].cls == true and named["it"].size == _size(true)
    assert math.hypot(named["it"].pose[0] - x, named["it"].pose[1] - y) < 1e-9, named["it"].pose


@given(st.sampled_from(PAIRS), st.floats(-0.5, 0.5), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi),
       st.lists(st.tuples(st.floats(-0.005, 0.005), st.floats(-0.005, 0.005), st.floats(0.03, 0.3),
                          st.floats(0.6, 0.95)), min_size=1, max_size=6))
@settings(max_examples=60, deadline=None)
def test_an_object_never_labelled_its_class_is_named_by_its_belief(pair, x, y, yaw, views):
    """Every view calls a loofah a bowl (a milk a shampoo, ...), giving its class 3-30%: the
    scene has a loofah and no bowl, so the estimate is the loofah, with the loofah's size."""
    true, alike = pair
    ests = [_est(alike, (x + dx, y + dy), yaw, {alike: s, true: b}, -1.0) for dx, dy, b, s in views]
    obj = ObjectState("it", true, (x, y, 0.74, 0.0, 0.0, yaw), _size(true))
    named = _name(ests, [obj])
    assert set(named) == {"it"} and named["it"].cls == true and named["it"].size == _size(true)


@given(st.sampled_from(PAIRS), st.floats(-0.5, 0.5), st.floats(0.12, 0.4), st.floats(-math.pi, math.pi),
       st.floats(0.6, 0.9), st.floats(0.03, 0.3), st.floats(0.6, 0.9), st.floats(0.03, 0.3), st.booleans())
@settings(max_examples=60, deadline=None)
def test_look_alikes_side_by_side_keep_their_own_names(pair, x, gap, direction, sa, ba, sb, bb, order):
    """A cup and a mug (a coke and a sprite, ...) both in the scene, each estimated with its
    own label from one view: never swapped, whatever the beliefs' look-alike mass."""
    a, b = pair
    pa = (x, 0.0)
    pb = (x + gap * math.cos(direction), gap * math.sin(direction))
    ests = [_est(a, pa, 0.0, {a: sa, b: ba}, -1.0), _est(b, pb, 0.0, {b: sb, a: bb}, -1.0)]
    objs = [ObjectState("oa", a, (*pa, 0.74, 0.0, 0.0, 0.0), _size(a)),
            ObjectState("ob", b, (*pb, 0.74, 0.0, 0.0, 0.0), _size(b))]
    named = _name(ests if order else ests[::-1], objs)
    assert {k: v.cls for k, v in named.items()} == {"oa": a, "ob": b}


def test_depth_evidence_of_a_look_alike_model_outweighs_a_weak_label():
    """Views whose depth fits the cup model better (class_loglik) name a cup even when the
    labels lean to the mug; without that evidence the labels decide."""
    from dataclasses import replace

    from srp_kb.tasks.perception_naming import class_evidence, name_cost

    views = [replace(_est("Mug", (0.0, 0.0), 0.0, {"Mug": 0.6, "Cup": 0.3}, -1.0), class_loglik={"Mug": -2.0, "Cup": -1.2})
             for _ in range(3)]
    ev = class_evidence(views)
    assert ev["Cup"] == 0.0 and math.isclose(ev["Mug"], -2.4)
    belief = {"Mug": 0.6, "Cup": 0.3}
    assert name_cost(belief, ev, "Cup", "Mug") < name_cost(belief, ev, "Mug", "Mug")
    assert name_cost(belief, {}, "Cup", "Mug") > name_cost(belief, {}, "Mug", "Mug")


CLASSES = ("Cup", "Mug", "Bowl", "Fork", "Coke")


@st.composite
def _scene(draw):
    """A manifest of 1-7 objects over a few classes, each seen in 1-4 views with a noisy
    class belief (the right class most likely, a look-alike some mass), and 0-3 false
    positives seen in one view each with a weaker score (30-50%)."""
    counts = draw(st.lists(st.integers(0, 3), min_size=len(CLASSES), max_size=len(CLASSES)).filter(lambda c: sum(c)))
    manifest = [(f"{c.lower()}_{k + 1}", c) for c, n in zip(CLASSES, counts, strict=True) for k in range(n)]
    cells = draw(st.lists(st.tuples(st.integers(-4, 4), st.integers(-3, 3)), min_size=len(manifest) + 3,
                          max_size=len(manifest) + 3, unique=True))
    spots = [(0.15 * i + draw(st.floats(-0.02, 0.02)), 0.15 * j) for i, j in cells]   # >= 11 cm apart
    views, truth = [], []
    for (_oid, cls), xy in zip(manifest, spots, strict=False):
        other = draw(st.sampled_from([c for c in CLASSES if c != cls]))
        for _ in range(draw(st.integers(1, 4))):
            b = draw(st.floats(0.55, 0.95))
            views.append(_est(cls, xy, 0.0, {cls: b, other: (1 - b) * 0.8}, -1.0))
        truth.append((cls, xy))
    fps = draw(st.integers(0, 3))
    for xy in spots[len(manifest):len(manifest) + fps]:
        cls = draw(st.sampled_from(CLASSES))
        views.append(_est(cls, xy, 0.0, {cls: draw(st.floats(0.3, 0.5))}, -3.0))
    order = draw(st.permutations(range(len(views))))
    return manifest, [views[i] for i in order], truth


def _named(views, manifest, memory=None):
    from srp_kb.tasks.perception_digest import merge_groups
    from srp_kb.tasks.perception_naming import name_estimates

    merged, groups = merge_groups(views, 0.06)
    names = name_estimates(groups, merged, manifest, memory)
    return {sid: (round(merged[i].pose[0], 6), round(merged[i].pose[1], 6)) for i, sid in names.items()}


def _cls(oid):
    return oid.split("_")[0].capitalize()


@given(_scene())
@settings(max_examples=30, deadline=None)
def test_every_manifest_slot_is_filled_by_an_object_of_its_class_and_no_false_positive(scene):
    """Each object of the manifest is named after an id of its class (one each), false
    positives (one weak view) are left out: the manifest is all naming knows of the scene."""
    manifest, views, truth = scene
    named = _named(views, manifest)
    assert set(named) == {k for k, _ in manifest}
    got = sorted((_cls(k), xy) for k, xy in named.items())
    want = sorted((c, (round(x, 6), round(y, 6))) for c, (x, y) in truth)
    assert got == want


@given(_scene(), st.randoms(use_true_random=False))
@settings(max_examples=20, deadline=None)
def test_names_do_not_depend_on_the_order_views_come_in(scene, rnd):
    """The same views in another order give the same names (the fixed geometric order of
    same-class objects), so the same --seed names alike."""
    manifest, views, _ = scene
    again = list(views)
    rnd.shuffle(again)
    assert _named(views, manifest) == _named(again, manifest)


@given(_scene(), st.randoms(use_true_random=False))
@settings(max_examples=20, deadline=None)
def test_same_class_ids_follow_the_runs_memory(scene, rnd):
    """Where this run's earlier perception called an object cup_2, the estimate near there is
    cup_2 again, whatever the geometric order would say."""
    manifest, views, truth = scene
    first = _named(views, manifest)
    # the memory: the same places under same-class ids shuffled
    memory = {}
    for cls in {c for _, c in manifest}:
        ids = [k for k, c in manifest if c == cls]
        where = [first[k] for k in ids]
        rnd.shuffle(where)
        for k, (x, y) in zip(ids, where, strict=True):
            memory[k] = ObjectState(k, cls, (x + 0.01, y - 0.01, 0.74, 0.0, 0.0, 0.0), _size(cls))
    again = _named(views, manifest, memory)
    for k, o in memory.items():
        assert again[k] == (round(o.pose[0] - 0.01, 6), round(o.pose[1] + 0.01, 6))


def test_a_missing_object_leaves_its_slot_unfilled():
    """Two cups in the manifest, one seen: one cup id is named, the other left for ``missed``;
    a bowl seen but not in the manifest as a bowl and with no belief for cup names nothing."""
    views = [_est("Cup", (0.1, 0.0), 0.0, {"Cup": 0.9}, -1.0), _est("Bowl", (0.4, 0.0), 0.0, {"Bowl": 0.9}, -1.0)]
    named = _named(views, [("cup_1", "Cup"), ("cup_2", "Cup")])
    assert named == {"cup_1": (0.1, 0.0)}


@given(st.sampled_from(CLASSES), st.floats(-0.5, 0.5), st.floats(0.07, 0.2), st.floats(0.6, 0.8),
       st.floats(0.0, 0.1), st.floats(-1.5, -0.2), st.floats(0.6, 3.0))
@settings(max_examples=30, deadline=None)
def test_of_two_estimates_for_one_slot_the_one_the_depth_explains_better_is_named(cls, x, gap, b, db, lik, worse):
    """One object of the class, two one-view estimates a few cm apart (a duplicate the merge
    kept apart): the better fit is named even when the worse fit's label score is a bit higher."""
    good = _est(cls, (x, 0.0), 0.0, {cls: b}, lik)
    bad = _est(cls, (x + gap, 0.0), 0.0, {cls: min(b + db, 0.95)}, lik - worse)
    assert _named([bad, good], [("it", cls)]) == {"it": (round(x, 6), 0.0)}


def _unconfirmed(views, manifest):
    from srp_kb.tasks.perception_digest import merge_groups
    from srp_kb.tasks.perception_naming import unconfirmed

    merged, groups = merge_groups(views, 0.06)
    return unconfirmed(groups, merged, manifest)


@given(st.sampled_from(PAIRS), st.floats(-0.5, 0.5), st.floats(0.21, 0.5), st.floats(-math.pi, math.pi),
       st.lists(st.tuples(st.floats(0.6, 0.95), st.floats(0.02, 0.3)), min_size=2, max_size=6),
       st.integers(0, 5), st.floats(0.6, 0.95))
@settings(max_examples=60, deadline=None)
def test_look_alikes_every_view_labels_alike_are_a_guess_until_a_view_labels_one_rightly(
        pair, x, gap, direction, views, right_at, score):
    """A coke and a sprite (a cup and a mug, ...) in the scene, every view labels both the
    look-alike (snack_a's coke and sprite, both "Sprite" from the first stand): naming fills
    both slots, but the true one's slot is a guess (``unconfirmed`` names it, so perception
    looks from another stand); once one view from another stand labels the object its own
    class it is not."""
    true, alike = pair
    pa = (x, 0.0)
    pb = (x + gap * math.cos(direction), gap * math.sin(direction))
    ests = [_est(alike, p, 0.0, {alike: s, true: b}, -1.0) for p in (pa, pb) for s, b in views]
    manifest = [("a", true), ("b", alike)]
    assert true in _unconfirmed(ests, manifest)
    k = right_at % len(views)
    right = _est(true, pa, 0.0, {true: score, alike: 0.05}, -1.0)
    right.stand = 1
    fixed = [*ests[:k], right, *ests[k + 1:]]
    assert _unconfirmed(fixed, manifest) == []


@given(_scene())
@settings(max_examples=30, deadline=None)
def test_rightly_labelled_views_leave_no_guess(scene):
    """Every object seen with its own label (the generator's scenes): nothing is unconfirmed,
    so the look stops at the first stand as before."""
    manifest, views, _ = scene
    assert _unconfirmed(views, manifest) == []


#: snack_a's start, DIGEST's estimates of the first two stands (seed 0): the coke (0.55, -0.35)
#: labelled sprite twice from the first stand and coke once from the second, the sprite
#: (0.53, 0.33) sprite twice from the first and coke twice from the second
SNACK_A = [
    (0, "Sprite", (0.55, -0.352), {"Coke": 0.2, "Sprite": 0.7}, -0.99),
    (0, "Sprite", (0.55, -0.35), {"Coke": 0.03, "Sprite": 0.95}, -1.08),
    (0, "Sprite", (0.53, 0.33), {"Coke": 0.07, "Sprite": 0.89}, -1.67),
    (0, "Sprite", (0.53, 0.33), {"Coke": 0.19, "Sprite": 0.63}, -1.44),
    (1, "Coke", (0.55, -0.35), {"Coke": 0.71, "Pringles": 0.08, "Sprite": 0.13}, -1.12),
    (1, "Coke", (0.53, 0.33), {"Coke": 0.88, "Pringles": 0.03, "Sprite": 0.06}, -1.35),
    (1, "Coke", (0.53, 0.329), {"Coke": 0.89, "Sprite": 0.07}, -0.81),
]


def test_snack_a_coke_and_sprite_labelled_both_from_as_many_stands_are_a_guess():
    """Each of the two is labelled coke from one stand and sprite from the other: naming them
    either way is a guess (``unconfirmed``), so perception drives to the third stand; a
    third stand that labels each its own class settles it (views of one stand count once)."""
    def views(rows):
        out = []
        for stand, cls, xy, belief, lik in rows:
            e = _est(cls, xy, 0.0, belief, lik)
            e.stand = stand
            out.append(e)
        return out

    manifest = [("tray", "Tray"), ("coke", "Coke"), ("sprite", "Sprite"), ("pringles", "Pringles")]
    assert _unconfirmed(views(SNACK_A), manifest) == ["Coke", "Sprite"]
    third = [(2, "Coke", (0.55, -0.35), {"Coke": 0.8, "Sprite": 0.1}, -1.0),
             (2, "Sprite", (0.53, 0.33), {"Sprite": 0.8, "Coke": 0.1}, -1.0)]
    assert _unconfirmed(views(SNACK_A + third), manifest) == []
    named = _named(views(SNACK_A + third), manifest)
    assert named["coke"] == (0.55, -0.35) and named["sprite"] == (0.53, 0.33)


@given(st.lists(st.floats(0.6, 0.95), min_size=1, max_size=4), st.floats(0.6, 0.95), st.floats(0.02, 0.3))
@settings(max_examples=30, deadline=None)
def test_frames_of_one_stand_are_one_vote(same, other, alike):
    """Any number of frames from one stand labelling a coke a sprite weigh as one stand's vote
    against one frame from another stand labelling it a coke (``stand_belief``)."""
    from models.digest import EstimatedObject
    from srp_kb.tasks.perception_digest import stand_belief

    def est(stand, cls, b, rest):
        e = EstimatedObject("x", cls, (0.0, 0.0, 0.74, 0.0, 0.0, 0.0), _size(cls), {cls: b, rest: alike}, -1.0, 0,
                            (0, 0, 1, 1))
        e.stand = stand
        return e

    views = [est(0, "Sprite", b, "Coke") for b in same] + [est(1, "Coke", other, "Sprite")]
    belief = stand_belief(views)
    assert math.isclose(belief["Coke"], (alike + other) / 2)
    assert math.isclose(belief["Sprite"], (sum(same) / len(same) + alike) / 2)
