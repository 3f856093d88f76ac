"""Relations a DIGEST estimate decides by less than its error: a guess, so look again.

The scene-graph rules (CONTRACT section 2) have sharp thresholds: ``near`` at a 0.10 m
footprint gap, ``on`` a tray while the footprint centre is over its surface.  DIGEST's
estimate of a thin, long object (a knife, a fork, a remote: its depth differs from the
table's by a centimetre or two, and the views along it see only its ends,
:mod:`models.digest_views`) is a few centimetres off from one stand's views -- 4.7 cm in
round 7's gen_0 (a knife by a tray's rim) and gen_7 (a remote 10 cm from a milk).  A
relation that such an estimate decides by less than that error is a guess between two
graphs, like a look-alike naming that swapping would hardly cost more
(:func:`srp_kb.tasks.perception_naming.unconfirmed`): ``perceive_digest`` then looks from
another stand, whose viewpoint sees the object from another side, and the pose is chosen and
refined over every frame of both (:mod:`srp_kb.tasks.perception_views`).

``borderline(objects, known, margin)``: the ids of thin objects (class model at most
``THIN_HEIGHT`` high, footprint aspect >= ``ViewRefineConfig.min_aspect``) that, after the resting-pose projection
(:func:`srp_kb.tasks.belief_graph.settle`), lie within ``margin`` of a relation boundary:

- a footprint gap to an object on the same supporter within ``margin`` of ``NEAR_GAP``;
- a footprint centre within ``margin`` of the edge of a surface (a tray, a plate) whose
  footprint overlaps the object's grown by ``margin``: on it or beside it.

Nothing here reads a true pose.
"""

from __future__ import annotations

from collections.abc import Sequence

from models.digest_views import ViewRefineConfig, footprint_aspect
from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.geometry import footprint
from srp_kb.scene.graph import NEAR_GAP, ObjectState, compute_scene_graph
from srp_kb.tasks.belief_graph import settle

#: a thin object's estimate from one stand is this far off (m): round 7's knife and remote 4.7 cm
BOUNDARY_MARGIN = 0.04
#: a thin object stands at most this high (m): its depth differs little from the table's
THIN_HEIGHT = 0.03


def thin_class(cls: str, config: ViewRefineConfig = ViewRefineConfig()) -> bool:
    """Whether the class's model is low (at most ``THIN_HEIGHT``) with a footprint at least
    ``min_aspect`` times as long as wide (a knife, not a cereal box)."""
    cat = get_catalog()
    if cls not in cat:
        return False
    size = tuple(float(v) for v in cat.get(cls).size)
    return size[2] <= THIN_HEIGHT and footprint_aspect((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), size) >= config.min_aspect


def borderline(objects: Sequence[ObjectState], known: Sequence[ObjectState],
               margin: float = BOUNDARY_MARGIN) -> list[str]:
    """Ids of thin ``objects`` whose relations lie within ``margin`` of a rule's threshold
    (module docstring); ``known`` are the mapped furniture (they stay as they are)."""
    cat = get_catalog()
    thin = [o.id for o in objects if thin_class(o.cls)]
    if not thin:
        return []
    movable = {o.id for o in objects}
    settled = settle([*known, *objects], movable)
    by_id = {o.id: o for o in settled}
    graph = compute_scene_graph(settled, "tabletop")
    prints = {k: footprint(o.pose, o.size) for k, o in by_id.items()}
    out = []
    for t in thin:
        ft, sup = prints[t], graph.supporter.get(t)
        for k, o in by_id.items():
            if k == t:
                continue
            fo = prints[k]
            same = k in movable and sup is not None and graph.supporter.get(k) == sup
            if same and abs(ft.distance(fo) - NEAR_GAP) < margin:
                out.append(t)       # near or not by less than the margin
                break
            edge = (cat.is_surface(o.cls) and not cat.get(o.cls).is_landmark and graph.supporter.get(k) != t
                    and fo.intersects(ft.buffer(margin)))
            if edge and fo.exterior.distance(ft.centroid) < margin:
                out.append(t)       # on it or beside it by less than the margin
                break
    return sorted(out)
