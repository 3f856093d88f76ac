"""The demonstrated layout as the first place to try (seed 3.4.2: the scene graph of the
demonstrated goal holds the objects' poses as well as their relations; 3.5.3: place poses
are sampled in the free space so that the goal relations hold).

The planner works on relations only, and a place samples its pose without knowing where the
objects still to come will need room: on a crowded tray the first objects placed can leave
no spot for the last (a plate at the tray's centre, a lying shampoo with no 19 x 8 cm left
beside the knife). The demonstration itself is one arrangement in which every goal relation
holds at once. :func:`place_hints` maps where the taught task had the placed object -- its
footprint in the frame of its goal supporter, and in the frame of the anchor of a near
place -- onto where that reference object is seen now (a rigid motion in the plane: the
change of the reference's position and yaw). The place sampler
(:func:`srp_kb.sim.place_poses.sample_place_poses`) tries poses covering these footprints
first; every pose still has to pass the sampler's own tests (free, inside the support, the
relation holding), so a hint that does not fit the world as it is now is simply not used.

Only what the robot perceived is read: the taught task's object poses (the teach
perception) and the poses of the present perception.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from shapely.affinity import rotate, translate
from shapely.geometry import Polygon

from srp_kb.scene.geometry import footprint

if TYPE_CHECKING:
    from srp_kb.kb import TaskRecord
    from srp_kb.planning import Action
    from srp_kb.scene.graph import ObjectState


def moved_footprint(fp: Polygon, ref_then: Sequence[float], ref_now: Sequence[float]) -> Polygon:
    """``fp`` carried along by the rigid planar motion that takes the pose ``ref_then``
    (x, y, ..., yaw at index 5) to ``ref_now``: turned by the yaw change about the old
    reference position, then shifted by the position change."""
    turn = math.remainder(float(ref_now[5]) - float(ref_then[5]), 2 * math.pi)
    out = rotate(fp, turn, origin=(float(ref_then[0]), float(ref_then[1])), use_radians=True)
    return translate(out, float(ref_now[0]) - float(ref_then[0]), float(ref_now[1]) - float(ref_then[1]))


def place_hints(record: TaskRecord, matching: Mapping[str, str], seen: Sequence[ObjectState],
                step: Action) -> list[Polygon]:
    """Footprints (world frame, now) where the demonstration had the object of the place
    ``step`` (start ids): relative to its goal supporter when the step places it there, and
    relative to the anchor of a ``place_near`` (in that order: the sampler prefers the first
    it can use); [] when the object or the reference is not
    in the taught task or not seen now."""
    if step.name not in ("place_on", "place_in", "place_near"):
        return []
    obj, target = step.args[0], step.args[1]
    goal_id = {s: g for g, s in matching.items()}
    demo = {o.id: o for o in record.objects}
    now = {o.id: o for o in seen}
    g_obj, g_target = goal_id.get(obj), goal_id.get(target)
    if g_obj not in demo or g_target is None:
        return []
    support = next((b for r, a, b in record.goal if a == g_obj and r in ("on", "in")), None)
    if step.name == "place_near":   # the supporter's frame first: the whole layout moves with it
        refs = [*([support] if support is not None else []), g_target]
    else:
        refs = [g_target] if support == g_target else []
    fp = footprint(demo[g_obj].pose, demo[g_obj].size)
    out = []
    for ref in dict.fromkeys(refs):
        s = matching.get(ref)
        if ref in demo and s in now:
            out.append(moved_footprint(fp, demo[ref].pose, now[s].pose))
    return out
