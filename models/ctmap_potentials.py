"""The potentials of CT-Map (seed 4.3): geometry, measurement and context, all batched.

Every function works on whole particle sets at once: ``N`` objects x ``M`` particles are
flattened to ``P = N * M`` where that is convenient, never looped over in Python.

Object frames follow the project convention: a pose ``(x, y, z, roll, pitch, yaw)`` puts
the frame at the centre of the bottom face of the bounding box; the box spans
``[-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz]`` in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from models.render import euler_to_matrix


@dataclass(frozen=True)
class CameraView:
    """One camera frame as tensors: what every potential needs from an RGB-D observation.

    :param Tensor depth: shape [H, W], metres along the optical axis, ``inf`` where none
    :param Tensor K: shape [3, 3] intrinsics
    :param Tensor T_world_cam: shape [4, 4] (optical frame: z forward, x right, y down)
    """

    depth: Tensor
    K: Tensor
    T_world_cam: Tensor
    time: float
    #: [H, W] bool, pixels whose observed point lies on the floor (z < 1.5 cm); None: unknown
    floor: Tensor | None = None

    def with_floor(self) -> CameraView:
        """This view with :attr:`floor` computed from the depth (back-projection, z = 0 plane)."""
        H, W = self.depth.shape
        v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32), indexing="ij")
        K, T = self.K.float(), self.T_world_cam.float()
        dz = T[2, 0] * (u - K[0, 2]) / K[0, 0] + T[2, 1] * (v - K[1, 2]) / K[1, 1] + T[2, 2]
        z = T[2, 3] + self.depth.float() * dz
        return CameraView(self.depth, self.K, self.T_world_cam, self.time, torch.isfinite(z) & (z < 0.015))

    @property
    def height(self) -> int:
        return int(self.depth.shape[0])

    @property
    def width(self) -> int:
        return int(self.depth.shape[1])


def rotation_matrices(rpy: Tensor) -> Tensor:
    """Extrinsic XYZ Euler angles to rotation matrices (the renderer's :func:`euler_to_matrix`).

    :param Tensor rpy: shape [..., 3]
    :returns: shape [..., 3, 3]
    """
    return euler_to_matrix(rpy)


_UNIT_CORNERS = torch.tensor(
    [[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (0.0, 1.0)]
)


def box_corners(pose: Tensor, size: Tensor) -> Tensor:
    """The 8 corners of oriented boxes in the world.

    :param Tensor pose: shape [P, 6]
    :param Tensor size: shape [P, 3]
    :returns: shape [P, 8, 3]
    """
    local = _UNIT_CORNERS.to(pose) * size[:, None, :]
    R = rotation_matrices(pose[:, 3:])
    return torch.einsum("pij,pkj->pki", R, local) + pose[:, None, :3]


def project_boxes(pose: Tensor, size: Tensor, view: CameraView, max_range: float | Tensor = 6.0) -> tuple[Tensor, Tensor]:
    """Minimum enclosing image boxes ``b(o, x_t)`` of projected objects (seed 4.3.2).

    :param Tensor pose: shape [P, 6]
    :param Tensor size: shape [P, 3]
    :returns: boxes shape [P, 4] (u0, v0, u1, v1) clipped to the image, and in_view shape [P]
        (centre in front of the camera, within ``max_range`` (a number or [P]) and the box
        inside the image)
    """
    corners = box_corners(pose, size)
    T = view.T_world_cam.to(pose)
    R_cw = T[:3, :3].T
    cam = torch.einsum("ij,pkj->pki", R_cw, corners - T[:3, 3])
    z = cam[..., 2].clamp(min=0.05)
    K = view.K.to(pose)
    u = K[0, 0] * cam[..., 0] / z + K[0, 2]
    v = K[1, 1] * cam[..., 1] / z + K[1, 2]
    W, H = float(view.width), float(view.height)
    boxes = torch.stack(
        [u.amin(1).clamp(0, W), v.amin(1).clamp(0, H), u.amax(1).clamp(0, W), v.amax(1).clamp(0, H)], -1
    )
    centre = cam.mean(1)
    in_view = (
        (centre[:, 2] > 0.1)
        & (centre[:, 2] < max_range)
        & (boxes[:, 2] - boxes[:, 0] > 1.0)
        & (boxes[:, 3] - boxes[:, 1] > 1.0)
    )
    return boxes, in_view


def box_area(b: Tensor) -> Tensor:
    """:param Tensor b: shape [..., 4] -> shape [...]"""
    return (b[..., 2] - b[..., 0]).clamp(min=0) * (b[..., 3] - b[..., 1]).clamp(min=0)


def box_intersection(a: Tensor, b: Tensor) -> Tensor:
    """Pairwise intersection areas. :param a: [P, 4] :param b: [D, 4] :returns: [P, D]"""
    lt = torch.maximum(a[:, None, :2], b[None, :, :2])
    rb = torch.minimum(a[:, None, 2:], b[None, :, 2:])
    wh = (rb - lt).clamp(min=0)
    return wh[..., 0] * wh[..., 1]


def io_min(a: Tensor, b: Tensor) -> Tensor:
    """Intersection over minimum area, the function ``l`` of seed 4.3.2.

    :param Tensor a: shape [P, 4]
    :param Tensor b: shape [D, 4]
    :returns: shape [P, D] in [0, 1]
    """
    inter = box_intersection(a, b)
    smaller = torch.minimum(box_area(a)[:, None], box_area(b)[None, :]).clamp(min=1e-6)
    return inter / smaller


def iou(a: Tensor, b: Tensor) -> Tensor:
    """Intersection over union. :param a: [P, 4] :param b: [D, 4] :returns: [P, D]"""
    inter = box_intersection(a, b)
    union = box_area(a)[:, None] + box_area(b)[None, :] - inter
    return inter / union.clamp(min=1e-6)


def depth_log_similarity(rendered: Tensor, observed: Tensor, hit: Tensor, lam: float, sigma: float,
                         occluded_score: Tensor | float = 0.0, floor: Tensor | None = None,
                         explained: Tensor | None = None, hidden: Tensor | None = None) -> Tensor:
    """``log f = -lambda d`` (eq. 4.6), ``d`` a sum of squared depth differences over the rays
    that hit the hypothesised object, per ray ``(diff / sigma)^2 / 2 - 2`` clipped to [-2, 3]
    and divided by the ray count. The offset makes each ray a likelihood ratio against a
    background explanation: a hypothesis gains for every pixel it explains within ~2 sigma and
    loses for every pixel it claims at the wrong depth, so neither more nor fewer hits win by
    themselves. A surface in front of the hypothesis (an occluder) scores ``occluded_score``
    per ray ([P] or one number: 0 for an object believed occluded, -3 for one the detector
    sees); pixels of the floor (``floor`` [P, R]) earn nothing, so that flat hypotheses do not
    feed on the floor. Rays without a reading (non-finite ``observed``) cost nothing. Rays
    another mapped object already explains (``explained`` [P, R], :mod:`models.ctmap_explain`)
    earn nothing either: the background of their ratio is that object, not nothing; those of
    them on which the hypothesis lies behind that object's surface (``hidden`` [P, R]) score as
    occluded.

    :param Tensor rendered: shape [P, R]
    :param Tensor observed: shape [P, R]
    :param Tensor hit: shape [P, R]
    :returns: shape [P]
    """
    obs = torch.where(torch.isfinite(observed), observed, torch.full_like(observed, 1e3))
    diff = obs - torch.where(hit, rendered, obs)
    cost = (0.5 * (diff / sigma) ** 2 - 2.0).clamp(min=-2.0, max=3.0)
    occ = -torch.as_tensor(occluded_score, dtype=cost.dtype).reshape(-1, 1)
    cost = torch.where(diff < -4.0 * sigma, occ.expand_as(cost), cost)
    if floor is not None:
        cost = torch.where(floor, cost.clamp(min=0.0), cost)
    if explained is not None:
        cost = torch.where(explained, cost.clamp(min=0.0), cost)
    if hidden is not None:
        cost = torch.where(hidden, occ.expand_as(cost), cost)
    # no reading (the kinect's missing pixels at edges and out of range) says nothing: were it
    # scored as "far", a hypothesis would gain by claiming fewer of the frayed edge pixels
    cost = torch.where(torch.isfinite(observed), cost, torch.zeros_like(cost))
    d = (cost * hit).sum(-1) / hit.shape[-1]
    return -lam * d


def _hull_extent(pose: Tensor, size: Tensor) -> Tensor:
    """The world-axis-aligned hull's side lengths (x, y, z) of oriented boxes (rotation about z). [P, 3]"""
    c, s = pose[:, 5].cos().abs(), pose[:, 5].sin().abs()
    return torch.stack([c * size[:, 0] + s * size[:, 1], s * size[:, 0] + c * size[:, 1], size[:, 2]], -1)


def footprint_overlap(pose_a: Tensor, size_a: Tensor, pose_b: Tensor, size_b: Tensor) -> Tensor:
    """Axis-aligned overlap (x, y, z extents) of the world boxes of a against b.

    Boxes are replaced by their world-axis-aligned hulls (rotation about z widens them).

    :param Tensor pose_a: shape [A, 6]
    :param Tensor pose_b: shape [B, 6]
    :returns: overlap lengths shape [A, B, 3]
    """
    def extents(pose: Tensor, size: Tensor) -> tuple[Tensor, Tensor]:
        ext = _hull_extent(pose, size)
        hx, hy = 0.5 * ext[:, 0], 0.5 * ext[:, 1]
        lo = torch.stack([pose[:, 0] - hx, pose[:, 1] - hy, pose[:, 2]], -1)
        hi = torch.stack([pose[:, 0] + hx, pose[:, 1] + hy, pose[:, 2] + size[:, 2]], -1)
        return lo, hi

    lo_a, hi_a = extents(pose_a, size_a)
    lo_b, hi_b = extents(pose_b, size_b)
    return (torch.minimum(hi_a[:, None], hi_b[None]) - torch.maximum(lo_a[:, None], lo_b[None])).clamp(min=0)


def physical_log_potential(
    pose: Tensor, size: Tensor, nb_pose: Tensor, nb_size: Tensor, nb_mask: Tensor,
    nb_container: Tensor, sigma_float: float, cap_float: float, kappa: float, tolerance: float = 0.02,
    own_container: Tensor | None = None,
    nb_floor: Tensor | None = None,
    own_support: Tensor | None = None,
    thin_share: float | None = None,
) -> Tensor:
    """The physical part of ``phi_cat`` (seed 4.3.3): no interpenetration, no floating.

    Floating: the gap between a particle's bottom and the nearest support under it (the floor
    z = 0, a neighbour's top, or a container's inside bottom) is scored by a Gaussian,
    truncated at ``cap_float`` so that an object whose supporter is not mapped yet is not
    pulled down. Interpenetration: the overlap volume over the smaller volume, squared. A
    particle of an object that holds nothing itself (``own_support`` [N, M] False: a can, not a
    table or a box) whose bottom lies below a support's surface under it while its top stands
    above that surface has sunk into the support (a can through a counter's top or a box's
    floor): that gap is not capped, the supporter is mapped. None: every gap capped.

    :param Tensor pose: shape [N, M, 6] particles
    :param Tensor size: shape [N, M, 3]
    :param Tensor nb_pose: shape [N, 6] each object's best particle
    :param Tensor nb_size: shape [N, 3]
    :param Tensor nb_mask: shape [N, N] bool, True where j is a neighbour of i (i != j)
    :param Tensor nb_container: shape [N] bool, neighbour j is a container
    :param Tensor own_container: shape [N, M] bool, the particle's class is a container (a
        box may hold its neighbour as much as a neighbour box may hold the object)
    :param Tensor nb_floor: shape [N], a container neighbour's inner floor above its bottom
        (None: 0.01, a box's base)
    :param thin_share: the touching tolerance per axis is at most this share of the thinner of
        the two boxes along it (world-axis hulls): a 1.5 cm DVD lying where a laptop lies overlaps
        it by its whole height, which a flat 2 cm tolerance reads as touching. None: ``tolerance``
    :returns: log potential shape [N, M]
    """
    N, M, _ = pose.shape
    flat_p, flat_s = pose.reshape(N * M, 6), size.reshape(N * M, 3)
    ov = footprint_overlap(flat_p, flat_s, nb_pose, nb_size).reshape(N, M, N, 3)
    tol: Tensor | float = tolerance
    if thin_share is not None:
        ext = torch.minimum(_hull_extent(flat_p, flat_s)[:, None], _hull_extent(nb_pose, nb_size)[None]).reshape(N, M, N, 3)
        tol = (thin_share * ext).clamp(max=tolerance)
    vol = (ov - tol).clamp(min=0).prod(-1)  # touching (within ``tolerance``) is not penetrating
    vmin = torch.minimum(flat_s.prod(-1).reshape(N, M, 1), nb_size.prod(-1)[None, None, :]).clamp(min=1e-6)
    container = nb_container[None, None, :]
    if own_container is not None:
        container = container | own_container[..., None]
    frac = torch.where(container, torch.zeros_like(vol), (vol / vmin).clamp(max=1.0))
    penetration = (frac * nb_mask[:, None, :]).sum(-1)
    # floating: supports whose footprint overlaps the particle's
    under = (ov[..., 0] > 0) & (ov[..., 1] > 0) & nb_mask[:, None, :]
    top = nb_pose[:, 2] + nb_size[:, 2]
    inner = nb_pose[:, 2] + (nb_floor if nb_floor is not None else 0.01)
    support_z = torch.where(nb_container, inner, top)[None, None, :].expand(N, M, N)
    gaps = torch.where(under, (pose[..., 2:3] - support_z).abs(), torch.full_like(support_z, 1e3))
    gap = torch.minimum(gaps.amin(-1), pose[..., 2].abs()).clamp(max=cap_float)
    if own_support is not None:
        below = support_z - pose[..., 2:3]
        sunk = under & (below > 0) & (pose[..., 2:3] + size[..., 2:3] > support_z) & ~own_support[..., None]
        gap = torch.maximum(gap, torch.where(sunk, below, torch.zeros_like(below)).amax(-1))
    return -0.5 * (gap / sigma_float) ** 2 - kappa * penetration**2


def category_affinity(categories: list[tuple[str, ...]]) -> Tensor:
    """Category co-occurrence between classes from the ontology (seed 4.3.3, ``phi_cat``).

    Affinity of two classes is the Jaccard overlap of their ancestor-category sets (the class
    itself not included; a class with no category is its own), so Shampoo and Soap (both
    toiletries) score high and Shampoo and Milk low.

    :returns: shape [C, C] in [0, 1]
    """
    C = len(categories)
    counts: dict[str, int] = {}
    for cats in categories:
        for c in set(cats):
            counts[c] = counts.get(c, 0) + 1
    # a root every other class shares ("Thing") says nothing about co-occurrence
    sets = [{c for c in cats if counts[c] <= max(2, C // 2)} for cats in categories]
    A = torch.zeros(C, C)
    for a in range(C):
        for b in range(C):
            union = sets[a] | sets[b]
            A[a, b] = len(sets[a] & sets[b]) / len(union) if union else 0.0
    return A


def context_log_potential(
    cls: Tensor, pose: Tensor, nb_cls: Tensor, nb_pose: Tensor, nb_mask: Tensor,
    affinity: Tensor, ins_mean: Tensor, ins_var: Tensor, ins_known: Tensor,
    w_cat: float, w_ins: float, sigma_cat: float, floor_cat: float,
) -> Tensor:
    """``sum_j log(w1 phi_cat + w2 phi_ins)`` against each neighbour's best particle (eq. 4.5).

    ``phi_cat`` is a Gaussian in the horizontal distance whose height is the category
    affinity of the two classes (plus a floor); ``phi_ins`` a Gaussian over the learnt offset
    between the two instances (Bayesian updates across visits), ``phi_cat`` while not learnt yet.

    :param Tensor cls: shape [N, M] long
    :param Tensor pose: shape [N, M, 6]
    :param Tensor nb_cls: shape [N] long
    :param Tensor nb_pose: shape [N, 6]
    :param Tensor nb_mask: shape [N, N] bool
    :param Tensor affinity: shape [C, C]
    :param Tensor ins_mean: shape [N, N, 3] learnt mean offset o_i - o_j
    :param Tensor ins_var: shape [N, N] predictive variance (m^2) of that offset
    :param Tensor ins_known: shape [N, N] bool
    :returns: shape [N, M]
    """
    offset = pose[:, :, None, :3] - nb_pose[None, None, :, :3]  # [N, M, N, 3]
    dxy2 = (offset[..., :2] ** 2).sum(-1)
    A = affinity[cls[:, :, None], nb_cls[None, None, :]]  # [N, M, N]
    phi_cat = floor_cat + (1 - floor_cat) * A * torch.exp(-0.5 * dxy2 / sigma_cat**2)
    d2 = ((offset - ins_mean[:, None]) ** 2).sum(-1)
    # an instance pair without history is expected to behave as its categories do: phi_ins
    # falls back to phi_cat (a constant there would only halve the context's say)
    phi_ins = torch.where(ins_known[:, None], torch.exp(-0.5 * d2 / ins_var[:, None].clamp(min=1e-4)), phi_cat)
    log_phi = torch.log(w_cat * phi_cat + w_ins * phi_ins)
    # mean over the neighbours (a geometric mean of the potentials): clutter does not let the
    # context outvote the detector by sheer number of neighbours
    n = nb_mask.sum(-1).clamp(min=1)[:, None]
    return (log_phi * nb_mask[:, None, :]).sum(-1) / n
