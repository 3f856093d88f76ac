"""A simulated object detector working from the segmentation mask, with a stated noise model.

It stands in for the R-CNN of seed 3.5.1, the Faster R-CNN of 4.5.1 and the simulated
detector of 5.6.1 ("returns a detection of an object if the object is in view, not fully
occluded, and within the effective observation range"; 5 m large, 4 m mid, 2.5 m small).

Two steps, kept apart so that statistics can reuse one rendered frame:

1. :meth:`Detector.visible` reads the mask: per visible scene object its pixel box, its
   visible pixel count, its visible fraction (visible pixels over the area of its
   unoccluded silhouette inside the image, the convex hull of its projected shape, times
   the shape's fill; the image border cutting an object off is not occlusion)
   and its distance from the camera.
2. :meth:`Detector.sample` draws the noise (one ``numpy.random.Generator``):

   - true positive with ``P_TP = tp_max * range_factor(d) * occlusion_factor(v)``, where
     ``range_factor`` falls linearly from 1 at ``near_range`` to ``tp_at_range`` at the size
     class's range R and is 0 beyond R, and ``occlusion_factor`` rises linearly from 0 at
     ``min_visible`` to 1 at ``full_visible`` (see :meth:`DetectorConfig.tp_probability`);
   - class confusion: the label becomes a look-alike with the table's rate ``r``. With the
     ``ideal`` sensor the draw is fresh every frame. With ``kinect`` (the default) the
     confusion persists, as a real CNN's does: a seeded hash of (instance id, coarse
     viewpoint bin: camera azimuth in ``viewpoint_bin_deg`` sectors and range in
     ``range_bin_m`` bands) makes the view a *confused view* with probability
     ``min(1, view_rate_scale * r)``; in a confused view the look-alike label comes with
     probability ``persist_strength`` per frame, elsewhere with ``fresh_scale * r``
     (:meth:`DetectorConfig.confusion_probability`);
   - box jitter: each box edge moves by ``N(0, jitter * box side)``;
   - false positives: ``Poisson(fp_per_frame)`` random boxes with plausible scores.

Score vectors are soft: the label ``U(score_low, score_high)``, its look-alikes share most of
the rest, the other classes a little; they sum to at most 1.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation
from shapely.geometry import Polygon
from shapely.geometry import box as shapely_box

from srp_kb.sim.camera import Frame, Intrinsics, to_camera

#: look-alike pairs and the rate at which the first is labelled as the second (and back)
DEFAULT_CONFUSIONS: tuple[tuple[str, str, float], ...] = (
    ("Milk", "Shampoo", 0.15),
    ("Bowl", "Loofah", 0.15),
    ("Coke", "Sprite", 0.15),
    ("Cup", "Mug", 0.10),
    ("Cereal", "CrackerBox", 0.10),
    ("Fork", "Spoon", 0.10),
    ("Knife", "Fork", 0.05),
    ("Pringles", "Coke", 0.05),
    ("DVD", "TVRemote", 0.05),
    ("Table", "Desk", 0.10),
    ("CoffeeTable", "Table", 0.05),
)

#: how much of the convex hull of a shape's projection its pixels fill when unoccluded
DEFAULT_FILL: tuple[tuple[str, float], ...] = (
    ("table", 0.45), ("sofa", 0.8), ("cabinet", 0.9), ("sink", 0.9),
)


@dataclass(frozen=True)
class DetectorConfig:
    """The noise model's settings (see the module docstring for the formulas)."""

    tp_max: float = 0.95
    #: P_TP at the effective range, as a fraction of tp_max (falls linearly from near_range)
    tp_at_range: float = 0.5
    near_range: float = 0.5
    #: effective observation range per size class (seed 5.6.1)
    ranges: Mapping[str, float] = field(default_factory=lambda: {"large": 5.0, "mid": 4.0, "small": 2.5})
    min_visible: float = 0.15
    full_visible: float = 0.6
    #: fewer visible pixels than this is never detected
    min_pixels: int = 12
    fp_per_frame: float = 0.2
    confusions: tuple[tuple[str, str, float], ...] = DEFAULT_CONFUSIONS
    jitter: float = 0.05
    score_low: float = 0.6
    score_high: float = 0.95
    fp_score_low: float = 0.3
    fp_score_high: float = 0.7
    #: share of the label's remaining mass given to its look-alikes, drawn uniformly
    lookalike_share: tuple[float, float] = (0.5, 0.9)
    fill: tuple[tuple[str, float], ...] = DEFAULT_FILL
    #: "ideal": confusions drawn afresh per frame; "kinect": persistent per instance and view
    sensor: str = "kinect"
    viewpoint_bin_deg: float = 60.0
    range_bin_m: float = 1.5
    view_rate_scale: float = 1.5
    persist_strength: float = 0.7
    fresh_scale: float = 0.3
    #: seeds the hash of the persistent confusions (a property of the "network", not of a run)
    confusion_seed: int = 0

    def __post_init__(self) -> None:
        if self.sensor not in ("ideal", "kinect"):
            raise ValueError(f"unknown sensor '{self.sensor}' (expected ideal or kinect)")

    def viewpoint_bin(self, bearing: float, distance: float) -> tuple[int, int]:
        """The coarse viewpoint bin (azimuth sector, range band) of a camera seen from an object."""
        a = int(math.floor((bearing % (2 * math.pi)) / math.radians(self.viewpoint_bin_deg)))
        return a, int(distance // self.range_bin_m)

    def confusion_hash(self, instance: str, vbin: tuple[int, int], salt: str = "view") -> float:
        """A uniform number in [0, 1) fixed by (confusion_seed, instance, viewpoint bin, salt)."""
        key = f"{self.confusion_seed}|{instance}|{vbin[0]}|{vbin[1]}|{salt}".encode()
        return int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "big") / 2.0**64

    def confusion_probability(self, rate: float, confused_view: bool) -> float:
        """Per-frame probability of the look-alike label under ``kinect``."""
        return self.persist_strength if confused_view else min(1.0, self.fresh_scale * rate)

    def range_of(self, size_class: str) -> float:
        return float(self.ranges.get(size_class, self.ranges.get("mid", 4.0)))

    def tp_probability(self, distance: np.ndarray, visible: np.ndarray, size_class: Sequence[str]) -> np.ndarray:
        """``P_TP`` [N] for distances [N] (m), visible fractions [N] and size classes [N]."""
        d = np.asarray(distance, dtype=float)
        v = np.asarray(visible, dtype=float)
        R = np.array([self.range_of(s) for s in size_class], dtype=float).reshape(d.shape)
        frac = np.clip((d - self.near_range) / np.maximum(R - self.near_range, 1e-6), 0.0, 1.0)
        range_factor = np.where(d <= R, 1.0 - (1.0 - self.tp_at_range) * frac, 0.0)
        occ = np.clip((v - self.min_visible) / max(self.full_visible - self.min_visible, 1e-6), 0.0, 1.0)
        return self.tp_max * range_factor * occ

    def lookalikes(self, cls: str) -> dict[str, float]:
        """The classes ``cls`` is mistaken for, with their rates."""
        out: dict[str, float] = {}
        for a, b, r in self.confusions:
            if a == cls:
                out[b] = out.get(b, 0.0) + r
            elif b == cls:
                out[a] = out.get(a, 0.0) + r
        return out


@dataclass
class Detection:
    """A 2-D box (u0, v0, u1, v1) in pixels, a score vector [C] over catalog.object_classes,
    its argmax ``label`` and ``score``. ``truth`` is the scene object id it came from (None
    for a false positive): for evaluation only, never read by inference."""

    box: tuple[float, float, float, float]
    scores: np.ndarray
    label: str
    score: float
    truth: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"box": [round(float(b), 1) for b in self.box], "label": self.label,
                "score": round(float(self.score), 3), "truth": self.truth}


@dataclass(frozen=True)
class VisibleObject:
    """What the mask says about one scene object in a frame (ground truth)."""

    id: str
    cls: str
    size_class: str
    box: tuple[float, float, float, float]
    pixels: int
    visible: float
    distance: float
    #: azimuth (rad, world) of the camera seen from the object's centre: the viewpoint
    bearing: float = 0.0


def _shape_points(shape: str, size: Sequence[float]) -> np.ndarray:
    """Points [K, 3] in the object frame (bottom-face centre) whose hull is the shape's."""
    sx, sy, sz = (float(s) for s in size)
    if shape in ("cylinder", "bowl", "mug", "can", "bottle", "sphere"):
        a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        ring = np.stack([0.5 * sx * np.cos(a), 0.5 * sy * np.sin(a)], axis=1)
        if shape == "sphere":
            zs = sz * (0.5 + 0.5 * np.array([-0.7, 0.0, 0.7]))
            scale = np.array([0.71, 1.0, 0.71])
            pts = [np.column_stack([ring * s, np.full(16, z)]) for z, s in zip(zs, scale, strict=True)]
            pts.append(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, sz]]))
            return np.concatenate(pts)
        return np.concatenate([np.column_stack([ring, np.zeros(16)]), np.column_stack([ring, np.full(16, sz)])])
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)])
    return corners * np.array([sx, sy, sz])


def silhouette_area(shape: str, pose: Sequence[float], size: Sequence[float], intr: Intrinsics, T: np.ndarray,
                    clip: bool = True) -> float:
    """Pixel area of the convex hull of the shape's projection, unoccluded; ``clip`` keeps
    only the part inside the image (being cut by the image border is not occlusion)."""
    pts = _shape_points(shape, size)
    R = Rotation.from_euler("xyz", pose[3:6]).as_matrix()
    world = pts @ R.T + np.asarray(pose[:3], dtype=float)
    pc = to_camera(world, T)
    if (pc[:, 2] <= 0.05).all():
        return 0.0
    pc[:, 2] = np.maximum(pc[:, 2], 0.05)
    uv = np.stack([intr.fx * pc[:, 0] / pc[:, 2] + intr.cx, intr.fy * pc[:, 1] / pc[:, 2] + intr.cy], axis=1)
    try:
        hull = ConvexHull(uv)
    except QhullError:                           # degenerate (all points on a line)
        return 0.0
    if clip:
        image = shapely_box(-0.5, -0.5, intr.width - 0.5, intr.height - 0.5)
        return float(Polygon(uv[hull.vertices]).intersection(image).area)
    return float(hull.volume)                    # a 2-D hull's "volume" is its area


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """Intersection over union of two image boxes ``(u0, v0, u1, v1)`` (pixels)."""
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


class Detector:
    """Seeded simulated detector; ``detect(frame, world)`` gives a list of :class:`Detection`."""

    def __init__(self, config: DetectorConfig | None = None, catalog: Any = None, seed: int = 0) -> None:
        if catalog is None:
            from srp_kb.scene.catalog import get_catalog

            catalog = get_catalog()
        self.config = config or DetectorConfig()
        self.catalog = catalog
        self.classes: list[str] = list(catalog.object_classes)
        self.index = {c: i for i, c in enumerate(self.classes)}
        self.rng = np.random.default_rng(seed)
        self._fill = dict(self.config.fill)
        known = set(self.classes)
        self._fp_classes = [c for c in self.classes if not getattr(catalog.get(c), "is_landmark", False)] or self.classes
        self._confusions = [(a, b, r) for a, b, r in self.config.confusions if a in known and b in known]

    # -- step 1: the mask --------------------------------------------------------------
    def visible(self, frame: Frame, world: Any) -> list[VisibleObject]:
        """Per scene object seen in ``frame.seg``: pixel box, pixel count, visible fraction, distance."""
        labels = frame.seg.astype(np.int32) + 1          # 0 = background
        counts = np.bincount(labels.ravel())
        slices = ndimage.find_objects(labels)            # bounding slices of labels 1..max
        states = {s.id: s for s in world.object_states()}
        cam = frame.T_world_cam[:3, 3]
        out: list[VisibleObject] = []
        for uid in (np.nonzero(counts[1:])[0]).tolist():
            oid = world.id_of_body(int(uid))
            if oid is None or oid not in states:
                continue
            n = int(counts[uid + 1])
            st = states[oid]
            info = self.catalog.get(st.cls)
            rs, cs = slices[uid]
            box = (float(cs.start), float(rs.start), float(cs.stop), float(rs.stop))
            area = silhouette_area(info.shape, st.pose, st.size, frame.intrinsics, frame.T_world_cam)
            expected = area * self._fill.get(info.shape, 1.0)
            vis = float(min(1.0, n / expected)) if expected > 0 else 1.0
            R = Rotation.from_euler("xyz", st.pose[3:6]).as_matrix()
            centre = np.asarray(st.pose[:3]) + R @ np.array([0.0, 0.0, 0.5 * st.size[2]])
            bearing = math.atan2(cam[1] - centre[1], cam[0] - centre[0])
            out.append(VisibleObject(oid, st.cls, info.size_class, box, int(n), vis,
                                     float(np.linalg.norm(centre - cam)), float(bearing)))
        return sorted(out, key=lambda o: o.id)

    # -- step 2: the noise ---------------------------------------------------------------
    def sample(self, visible: Sequence[VisibleObject], intrinsics: Intrinsics) -> list[Detection]:
        """Draw detections from ground-truth visibility (the noise model of the module docstring)."""
        cfg, rng = self.config, self.rng
        W, H = intrinsics.width, intrinsics.height
        dets: list[Detection] = []
        if visible:
            dist = np.array([o.distance for o in visible])
            vis = np.array([o.visible for o in visible])
            p_tp = cfg.tp_probability(dist, vis, [o.size_class for o in visible])
            p_tp[np.array([o.pixels for o in visible]) < cfg.min_pixels] = 0.0
            hit = rng.random(len(visible)) < p_tp
            u_conf = rng.random(len(visible))
            jit = rng.normal(0.0, cfg.jitter, size=(len(visible), 4))
            for k, obj in enumerate(visible):
                if not hit[k]:
                    continue
                label = self._confused_label(obj.cls, u_conf[k], obj)
                u0, v0, u1, v1 = obj.box
                w, h = u1 - u0, v1 - v0
                box = self._clip_box(u0 + jit[k, 0] * w, v0 + jit[k, 1] * h, u1 + jit[k, 2] * w, v1 + jit[k, 3] * h, W, H)
                s = rng.uniform(cfg.score_low, cfg.score_high)
                dets.append(self._make(label, s, box, obj.id))
        for _ in range(int(rng.poisson(cfg.fp_per_frame))):
            w, h = rng.uniform(0.04, 0.25) * W, rng.uniform(0.04, 0.25) * H
            u0, v0 = rng.uniform(0, W - w), rng.uniform(0, H - h)
            label = self._fp_classes[int(rng.integers(len(self._fp_classes)))]
            s = rng.uniform(cfg.fp_score_low, cfg.fp_score_high)
            dets.append(self._make(label, s, (u0, v0, u0 + w, v0 + h), None))
        return dets

    def detect(self, frame: Frame, world: Any) -> list[Detection]:
        """Detections in one frame: :meth:`visible` then :meth:`sample`."""
        return self.sample(self.visible(frame, world), frame.intrinsics)

    # -- helpers --------------------------------------------------------------------------
    def _confused_label(self, cls: str, u: float, obj: VisibleObject | None = None) -> str:
        """The label of a true positive of class ``cls``; ``u`` the frame's uniform draw."""
        cfg = self.config
        if cfg.sensor == "kinect" and obj is not None:
            alikes = [(b if a == cls else a, r) for a, b, r in self._confusions if cls in (a, b)]
            if not alikes:
                return cls
            vbin = cfg.viewpoint_bin(obj.bearing, obj.distance)
            total = sum(r for _, r in alikes)
            # which look-alike this instance is mistaken for from this view, and whether the
            # view is a confused one: both fixed by the hash
            pick = cfg.confusion_hash(obj.id, vbin, "which") * total
            acc, other = 0.0, alikes[-1][0]
            for c, r in alikes:
                acc += r
                if pick < acc:
                    other = c
                    break
            confused_view = cfg.confusion_hash(obj.id, vbin) < min(1.0, cfg.view_rate_scale * total)
            return other if u < cfg.confusion_probability(total, confused_view) else cls
        acc = 0.0
        for a, b, r in self._confusions:
            other = b if a == cls else a if b == cls else None
            if other is None:
                continue
            acc += r
            if u < acc:
                return other
        return cls

    @staticmethod
    def _clip_box(u0: float, v0: float, u1: float, v1: float, W: int, H: int) -> tuple[float, float, float, float]:
        u0, u1 = sorted((min(max(float(u0), 0.0), W), min(max(float(u1), 0.0), W)))
        v0, v1 = sorted((min(max(float(v0), 0.0), H), min(max(float(v1), 0.0), H)))
        return (u0, v0, max(u1, u0 + 1.0), max(v1, v0 + 1.0))

    def _make(self, label: str, s: float, box: tuple[float, float, float, float], truth: str | None) -> Detection:
        """A soft score vector [C]: ``s`` on the label, look-alikes most of the rest."""
        rng, cfg = self.rng, self.config
        scores = np.zeros(len(self.classes))
        residual = 1.0 - s
        alikes = [c for c in self.config.lookalikes(label) if c in self.index]
        if alikes:
            share = residual * rng.uniform(*cfg.lookalike_share)
            w = rng.dirichlet(np.full(len(alikes), 4.0))
            for c, wc in zip(alikes, w, strict=True):
                scores[self.index[c]] = share * wc
            residual -= share
        # half of what is left spreads over all classes as background, half stays unassigned
        scores += 0.5 * residual * rng.dirichlet(np.ones(len(self.classes)))
        scores[self.index[label]] = s
        return Detection(box, scores, label, float(s), truth)
