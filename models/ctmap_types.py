"""CT-Map's settings, its per-class table and its output (seed 4.3-4.6).

:class:`CTMapConfig` holds every setting of the filter, :class:`ClassTable` what the filter
needs per detector class (sizes, ``mu`` of eq. 4.3, roles, the category affinity of
``phi_cat`` and the primitive parts the depth term renders), :class:`MapObject` one entry of
the semantic map. ``models.ctmap`` re-exports all three.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from models.ctmap_context import ensure_rows
from models.ctmap_potentials import category_affinity
from models.ctmap_render import ClassParts
from models.render import primitives_from_parts

__all__ = ["CTMapConfig", "ClassTable", "MapObject"]


@dataclass(frozen=True)
class CTMapConfig:
    """Settings of CT-Map (seed 4.3-4.6; r1 = r2 = 0.5 and w1 = w2 = 0.5 as in 4.6)."""

    num_particles: int = 100
    iterations_per_frame: int = 2
    #: an object's particles are resampled when their ESS falls below this share of M (1: always)
    ess_threshold: float = 1.0
    r1: float = 0.5
    r2: float = 0.5
    move_after_s: float = 120.0       # out of view this long before u_move is possible (4.3.1)
    w_cat: float = 0.5
    w_ins: float = 0.5
    use_context: bool = True          # False gives T-Map
    #: the context in the existence posterior too (models.ctmap_existence); False: the
    #: detection rate alone, as T-Map (the ablation of that term)
    existence_context: bool = True
    #: False keeps only the physical part of phi_c (no interpenetration, no floating): the
    #: ablation that tells the co-occurrence's share of the lift from the physics'
    use_cooccurrence: bool = True
    sigma_pos: float = 0.015          # Sigma of eq. 4.2, metres
    sigma_rot: float = 0.06           # radians (yaw); roll/pitch get a tenth
    sigma_ref_size: float = 0.15      # objects larger than this (m) get a proportionally larger Sigma
    sigma_max_growth: float = 6.0
    depth_lambda: float = 3.0         # lambda of eq. 4.6 (per unit of mean per-ray cost)
    depth_sigma: float = 0.015        # depth noise scale of a ray, metres
    log_delta: float = -3.0           # log delta, out of view
    #: p_d of the miss term for an object in view but not detected (models.ctmap_filter.measurement); 0: seed 4.3.2 as written
    miss_p_detect: float = 0.6
    #: the existence's in-view count (models.ctmap_existence.in_view_weight): an undetected frame counts nothing where
    #: at most this share of the estimate's shape is unhidden by the observed depth, a whole frame from ``visible_full``
    #: (the simulated detector's occlusion ramp, 0.15 to 0.6 visible); ``occlusion_aware_existence`` False: the frustum alone
    visible_min: float = 0.15
    visible_full: float = 0.6
    occlusion_aware_existence: bool = True
    hl_floor: float = 1e-3            # keeps g > 0 for a particle off every detection
    box_agree_power: float = 1.0      # l = IoMin * (min area / max area)^power
    #: True: the box agreement of l is per side, (min w / max w) (min h / max h), instead of the areas'
    #: ratio: a thin object's particle whose yaw is wrong projects a box of the right area but the wrong
    #: aspect (a fork along the view ray is narrow and tall, across it wide and flat); the mAP's IoU
    #: >= 0.5 judges exactly that shape. False: the area ratio (round 5)
    box_agree_sides: bool = False
    ray_grid: int = 6                 # rays per particle: ray_grid^2
    max_range: float = 6.0
    track_min_frames: int = 2          # "several frames" (4.4): two, consistent in 3-D
    track_max_gap: int = 6            # frames a tentative track may go undetected
    assoc_iou: float = 0.3            # association of boxes across frames
    #: rays per side of the visible-part box the association also compares (models.ctmap_tracks.associate); 0: the
    #: projected boxes only (round 10, s10-14)
    assoc_visible_grid: int = 12
    assoc_dist: float = 0.15          # association of tentative tracks by their 3-D centres (m)
    assoc_compat: float = 0.1         # min belief . scores for a detection to feed an object
    explained_iou: float = 0.4        # a detection already explained by a mapped object
    detected_io_min: float = 0.5      # an object counts as detected in a frame
    class_jitter: float = 0.03
    neighbour_gap: float = 0.5        # footprint gap under which two objects are neighbours
    sigma_cat: float = 0.6            # spread of phi_cat, metres
    floor_cat: float = 0.05
    sigma_float: float = 0.02
    cap_float: float = 0.035
    #: a small object's particle straddling a mapped support's surface (sunk into it) pays the floating Gaussian
    #: uncapped (models.ctmap_potentials.physical_log_potential); False, the default: capped at ``cap_float`` (on
    #: together with ``assoc_visible_grid``, the 10-visit lounge map invented In(coke, cabinet) 4 times, either alone
    #: did not; round 11, docs/benchmarks.md "Round 11 (15h)")
    sunk_uncapped: bool = False
    kappa_penetration: float = 4.0
    #: rays of a contained object's hypothesis that its confirmed container's shape explains earn no gain in eq. 4.6
    #: (models.ctmap_explain); a container counts from this many detections (the map's publication count); 0: off
    #: (round 10: a can in a box gained most by coinciding with the box's front wall in frames it was not detected)
    explain_hits: int = 3
    #: the physical part of phi_c (no interpenetration, no floating) against every mapped object a particle
    #: touches: the mature ones and every mapped support, wherever the object's best particle is
    #: (models.ctmap_filter.context); False: only against Gamma(i), the mature neighbours of the best particle
    #: (round 10: a particle that moved (eq. 4.3) onto another table was checked against the old table's
    #: neighbours, and one resting on a support mapped fewer than ``mature_hits`` times counted as floating)
    physical_all: bool = True
    #: the interpenetration's touching tolerance (2 cm) is at most this share of the thinner box along each axis
    #: (models.ctmap_potentials.physical_log_potential; the existence's ``_share_inside`` keeps a quarter too):
    #: with the flat 2 cm a plate, a DVD, a fork or a remote could lie inside any object (or its twin track) for
    #: free. None: the flat tolerance
    penetration_thin_share: float | None = 0.25
    mature_hits: int = 6              # detections before an object serves as context
    ins_obs_sigma: float = 0.10       # observation noise of the instance offsets (metres)
    #: large furniture (footprint side >= this, metres) takes its pose from its own points
    #: (models.ctmap_furniture); 0 disables
    furniture_extent: float = 0.6
    furniture_points: int = 4000      # points kept per object (a random subset beyond)
    furniture_share: float = 0.8      # share of its particles re-drawn at the fitted pose
    furniture_min_score: float = 0.5  # share of the points the fitted footprint must hold
    #: log-weight cost of a particle outside every known room outline (models.ctmap_rooms)
    outside_penalty: float = 30.0


@dataclass(frozen=True)
class ClassTable:
    """What CT-Map needs per class, in the detector's class order.

    :param Tensor size: shape [C, 3]; ``mu`` [C] seconds; ``support``/``container`` [C] bool;
        ``affinity`` [C, C]
    """

    names: tuple[str, ...]
    size: Tensor
    mu: Tensor
    support: Tensor
    container: Tensor
    affinity: Tensor
    #: the catalog's primitive shapes; None renders every class as its bounding box
    parts: ClassParts | None = None
    #: [C] the detector's effective range per class (m; seed 5.6.1); None: no limit. Beyond
    #: it an object counts as out of view: not being detected there says nothing
    range: Tensor | None = None
    #: [C] bool, a half turn about z maps the class's shape onto itself (boxes; bodies of
    #: revolution); None: no class does
    half_turn: Tensor | None = None
    #: [C] height of a container's inner floor above its bottom (the catalog's ``in`` support
    #: area: 0.01 in a box, 0.7 in a sink over its base block); None: 0.01 for every container
    inner_floor: Tensor | None = None

    def floor_of(self, cls: Tensor) -> Tensor:
        """Per entry of ``cls`` (any shape) the inner floor's height above the bottom (m)."""
        if self.inner_floor is None:
            return torch.full(cls.shape, 0.01)
        return self.inner_floor[cls]

    def view_range(self, cls: Tensor, max_range: float) -> Tensor | float:
        """Per particle the range within which it counts as in view (``cls`` any shape)."""
        if self.range is None:
            return max_range
        return self.range[cls].clamp(max=max_range)

    @classmethod
    def from_catalog(cls, catalog: object) -> ClassTable:
        names = tuple(catalog.object_classes)  # type: ignore[attr-defined]
        infos = [catalog.get(n) for n in names]  # type: ignore[attr-defined]
        return cls(
            names=names,
            size=torch.tensor([i.size for i in infos], dtype=torch.float32),
            mu=torch.tensor([float(i.mu) for i in infos], dtype=torch.float32),
            support=torch.tensor([i.role in ("surface", "container") for i in infos]),
            container=torch.tensor([i.role == "container" for i in infos]),
            affinity=ensure_rows(category_affinity([tuple(i.categories) or (i.name,) for i in infos])),
            range=torch.tensor([float(i.detection_range) for i in infos], dtype=torch.float32),
            half_turn=torch.tensor([i.shape in ("box", "open_box") or i.symmetry == "z" for i in infos]),
            parts=ClassParts.from_primitives([primitives_from_parts(catalog.shape_parts(n)) for n in names]),  # type: ignore[attr-defined]
            inner_floor=torch.tensor([float(catalog.support_area(n, None, "in").height) if i.role == "container" else 0.01  # type: ignore[attr-defined]
                                      for n, i in zip(names, infos, strict=True)], dtype=torch.float32),
        )

    def index(self, name: str) -> int:
        return self.names.index(name)


@dataclass(frozen=True)
class MapObject:
    """One object of the semantic map: its class belief and pose estimate."""

    track: str
    cls: str
    class_belief: dict[str, float]
    pose: tuple[float, float, float, float, float, float]
    size: tuple[float, float, float]
    existence: float                 # detected frames over in-view frames (smoothed)
    last_seen: float
    #: (x, y, z) of the object's best particle when it was last detected; None: never
    seen_at: tuple[float, float, float] | None = None
