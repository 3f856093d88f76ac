"""When the search has found its target: confirmation from the robot's own views (seed 5.5).

The search of 5.5 ends "until the target object is found"; the detector of 5.6.1 is noisy
(eq. 5.2's P_FP, and look-alikes whose confusions persist per viewpoint, as a real CNN's do),
so one target-class box is not yet a find. :class:`Sightings` keeps every target-class and
look-alike detection as a world point (the bearing interval's middle at the detection's depth
range), grouped by place (``radius``). The detector's confusions persist per viewpoint bin
(camera azimuth sector seen from the object x 3-D range band: the sensor model of
:mod:`srp_kb.sim.detector`), so a bin, not a frame, is one piece of evidence: each bin votes
by its majority label (target vs look-alike; a frame with both at one place, a sprite and a
coke in one box, votes target). A place is **confirmed** when at least ``views_needed`` bins
vote target and more bins vote target than look-alike: the sign test of "target" against
"look-alike", each bin's label being ~4x likelier under its own object (P_TP of the right
label ~0.8 per bin against ~0.2); when one frame showed two such objects at the place (a
sprite beside the coke in one box) the look-alike votes are the other object's, and two
target bins suffice. An unconfirmed place asks for a check view from a bin not
yet looked from (:meth:`Sightings.next_check`, posed by
:func:`models.search_goals.fresh_view_pose`); a check that sees no target there counts a
miss (a bin is spent after ``bin_misses`` misses or one label), and after its check budget
(``max_checks`` plus one per target label, :meth:`Sightings.check_budget`) the place is dropped.

Nothing here reads the world: ground truth is left to the scorer
(:func:`srp_kb.tasks.search.score`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch

from models.slim_types import SeenDetection, SlimObservation


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def detection_xy(obs: SlimObservation, det: SeenDetection) -> tuple[float, float] | None:
    """A detection's world point: the middle of its bearing interval at its range (None without one)."""
    if det.range_m is None:
        return None
    span = _wrap(det.bearing_hi - det.bearing_lo)
    mid = det.bearing_lo + span / 2
    return obs.cam_xy[0] + det.range_m * math.cos(mid), obs.cam_xy[1] + det.range_m * math.sin(mid)


#: m, camera height above a searched surface, for a viewpoint's 3-D distance (detector bins)
HEIGHT_GAP = 0.6


def viewpoint_bin(bearing: float, dist: float, sector_deg: float = 60.0, band_m: float = 1.5) -> tuple[int, int]:
    """The detector's viewpoint bin of a camera at ``bearing`` (from the object, rad) and
    horizontal distance ``dist``: (azimuth sector, 3-D range band), as the sensor model
    states it (:meth:`srp_kb.sim.detector.DetectorConfig.viewpoint_bin`)."""
    a = int(math.floor((bearing % (2 * math.pi)) / math.radians(sector_deg)))
    return a, int(math.hypot(dist, HEIGHT_GAP) // band_m)


def bin_codes(bearing: torch.Tensor, dist: torch.Tensor, margin_deg: float = 0.0, margin_m: float = 0.0,
              sector_deg: float = 60.0, band_m: float = 1.5) -> torch.Tensor:
    """:func:`viewpoint_bin` of many cameras as one integer code each (sector * 1000 + band);
    -1 where the camera lies within ``margin_deg`` of a sector's edge or ``margin_m`` of a
    band's (the robot's estimate of the bin is then not sure)."""
    sector_f = torch.remainder(bearing, 2 * math.pi) / math.radians(sector_deg)
    band_f = torch.sqrt(dist * dist + HEIGHT_GAP**2) / band_m
    code = torch.floor(sector_f).long() * 1000 + torch.floor(band_f).long()
    frac_s = (sector_f - torch.floor(sector_f)) * sector_deg
    frac_b = (band_f - torch.floor(band_f)) * band_m
    unsure = (frac_s < margin_deg) | (frac_s > sector_deg - margin_deg) | (frac_b < margin_m) | (frac_b > band_m - margin_m)
    return torch.where(unsure, torch.full_like(code, -1), code)


#: a view votes only when its bin is sure: this far inside a sector (deg) and a band (m)
VOTE_MARGIN = (8.0, 0.12)
#: check views are posed this far inside a fresh bin
CHECK_MARGIN = (15.0, 0.25)


def code_of(vbin: tuple[int, int]) -> int:
    return vbin[0] * 1000 + vbin[1]


@dataclass
class Sighting:
    """Detections of the target or a look-alike near one place: mean position, per viewpoint
    bin the target labels and the look-alike-only labels seen from it, the bins already
    looked from, the checks asked for and the checks that saw nothing."""

    x: float
    y: float
    dist: float
    votes: dict[tuple[int, int], list[int]] = field(default_factory=dict)
    looked: set[tuple[int, int]] = field(default_factory=set)
    hits: int = 0
    checks: int = 0
    misses: int = 0
    #: the most target / look-alike detections one frame put at this place
    crowd: int = 0
    #: check views per viewpoint bin that saw nothing there
    missed: dict[tuple[int, int], int] = field(default_factory=dict)

    def add(self, x: float, y: float, vbin: tuple[int, int] | None, target: bool) -> None:
        if target:
            self.hits += 1
            self.x += (x - self.x) / self.hits
            self.y += (y - self.y) / self.hits
        if vbin is None:
            return
        self.looked.add(vbin)
        self.votes.setdefault(vbin, [0, 0])[0 if target else 1] += 1

    def tally(self) -> tuple[int, int]:
        """(bins whose majority label is the target, bins whose majority is a look-alike); where
        one frame showed two objects here, every bin with a target label counts for it."""
        con = sum(1 for t, a in self.votes.values() if a > t)
        if self.crowd >= 2:  # a look-alike beside the target: its labels are its own, not votes
            return sum(1 for t, _ in self.votes.values() if t > 0), con
        pro = sum(1 for t, a in self.votes.values() if t > a)
        return pro, con

    def confirmed(self, views_needed: int) -> bool:
        """At least ``views_needed`` viewpoint bins call it the target, and more than call it
        a look-alike (a persistent confusion labels a whole bin, so bins vote, not frames;
        each bin's vote is ~4x likelier right than wrong) unless one frame showed two objects
        there (a look-alike beside the target explains the look-alike votes)."""
        pro, con = self.tally()
        return pro >= views_needed and (self.crowd >= 2 or pro > con)


@dataclass(frozen=True)
class Confirmed:
    """A confirmed find: the estimated position and how many viewpoint bins called it the target."""

    x: float
    y: float
    views: int


class Sightings:
    """Target sightings and their confirmation by distinct viewpoints (see the module docstring)."""

    def __init__(self, target_cls: str, lookalikes: frozenset[str] | set[str] = frozenset(), radius: float = 0.5,
                 views_needed: int = 2, max_checks: int = 6, refute_margin: int = 2,
                 lookalike_checks: int = 0, bin_misses: int = 2) -> None:
        self.target = target_cls
        self.bin_misses = bin_misses
        self.refute_margin = refute_margin
        self.lookalike_checks = lookalike_checks
        self.lookalikes = frozenset(lookalikes) - {target_cls}
        self.radius = radius
        self.views_needed = views_needed
        self.max_checks = max_checks
        self.items: list[Sighting] = []
        self._checking: Sighting | None = None

    def _near(self, x: float, y: float) -> Sighting | None:
        best, best_d = None, self.radius
        for s in self.items:
            d = math.hypot(s.x - x, s.y - y)
            if d <= best_d:
                best, best_d = s, d
        return best

    @staticmethod
    def _bin(obs: SlimObservation, x: float, y: float) -> tuple[int, int] | None:
        """The viewpoint bin of the camera seen from (x, y), None when not sure of it."""
        dx, dy = obs.cam_xy[0] - x, obs.cam_xy[1] - y
        code = int(bin_codes(torch.tensor([math.atan2(dy, dx)]), torch.tensor([math.hypot(dx, dy)]), *VOTE_MARGIN)[0])
        return None if code < 0 else (code // 1000, code % 1000)

    def add(self, obs: SlimObservation) -> Confirmed | None:
        """Record ``obs``'s target-class and look-alike detections (the raw ones, before any
        look-alike is explained away); the first sighting this confirms, else None. A check
        view that saw no target at its sighting counts one miss. A look-alike counts against
        a place only when no target label came from there in the same frame (a sprite and a
        coke in one box give both labels)."""
        points = []
        for d in obs.detections:
            if (d.cls == self.target or d.cls in self.lookalikes) and (p := detection_xy(obs, d)) is not None:
                points.append((d.cls == self.target, p, float(d.range_m or 0.0)))
        hit: set[int] = set()
        for is_t, p, r in sorted(points, key=lambda q: not q[0]):  # target labels first
            s = self._near(*p)
            if s is None:
                s = Sighting(p[0], p[1], r)
                self.items.append(s)
            if is_t or id(s) not in hit:
                s.add(p[0], p[1], self._bin(obs, s.x, s.y), is_t)  # a bin not sure of: no vote
            if is_t:
                hit.add(id(s))
        per_place: dict[int, int] = {}
        for _, p, _ in points:
            if (s := self._near(*p)) is not None:
                per_place[id(s)] = per_place.get(id(s), 0) + 1
        for s in self.items:
            s.crowd = max(s.crowd, per_place.get(id(s), 0))
        c = self._checking
        if c is not None and id(c) not in hit:
            c.misses += 1
            if (b := self._bin(obs, c.x, c.y)) is not None:
                # a miss does not persist as a confusion does (P_TP into a box is ~0.55 from
                # the near band, drawn per frame): a bin is spent after bin_misses misses
                c.missed[b] = c.missed.get(b, 0) + 1
                if c.missed[b] >= self.bin_misses:
                    c.looked.add(b)
        self._checking = None
        for s in self.items:
            if s.confirmed(self.views_needed):
                return Confirmed(s.x, s.y, s.tally()[0])
        return None

    def open(self) -> list[Sighting]:
        """Target sightings still waiting for confirmation: not out of checks, and not refuted
        (look-alike bins outnumber target bins by ``refute_margin``: each bin's label is ~4x
        likelier under its own object, so the odds for the target are down 16-fold; or check
        views that saw nothing there outnumber its target labels by as many: a check sees a
        real target with P_TP ~0.6-0.8, a false positive ~never again); where one frame showed
        a target and a look-alike label at the place (a sprite beside the coke) the look-alike
        bins are the other object's and refute nothing. A new target label
        at a dropped place reopens it. A place with one look-alike bin and no target label is
        weak evidence for the target (the detector's confusions persist per viewpoint bin, so
        a target seen only from a confused bin is labelled a look-alike there): it may get
        ``lookalike_checks`` checks from a fresh bin (0 in the search loop: one such check
        per place cost the lounge's seed 0 its find, and the loop's own look-alike check,
        :meth:`models.search_goals.LookAlikes.next_check`, already takes one)."""
        return [s for s in self.items if not s.confirmed(self.views_needed) and self._worth_checking(s)]

    def _worth_checking(self, s: Sighting) -> bool:
        pro, con = s.tally()
        if not s.hits:  # look-alike labels only: weak evidence for a confused target
            return con <= 1 and s.checks < self.lookalike_checks
        if s.crowd >= 2:  # a look-alike beside the target (one frame showed both): its bins are its own
            con = 0
        return s.checks < self.check_budget(s) and con - pro < self.refute_margin and s.misses - s.hits < self.refute_margin

    def check_budget(self, s: Sighting) -> int:
        """Checks a target sighting may get: ``max_checks``, plus one per target label seen
        there (a place labelled the target again and again is worth more looks; a false
        positive is refuted by its misses first), at most twice ``max_checks``."""
        return min(2 * self.max_checks, self.max_checks + s.hits)

    def next_check(self) -> Sighting | None:
        """The open sighting with the best tally (target sightings before look-alike-only
        ones); the next :meth:`add` tells whether
        that check saw it (pose it with :func:`models.search_goals.fresh_view_pose`)."""
        cands = self.open()
        if not cands:
            return None
        s = max(cands, key=lambda c: (c.hits > 0, c.tally()[0] - c.tally()[1], c.hits - c.misses))
        s.checks += 1
        self._checking = s
        return s

    def skip(self, drop: bool = False) -> None:
        """The check just asked for was not taken: the base could not reach its pose (the
        check stays spent) or, ``drop``, no reachable pose sees the sighting from another
        side (no more checks)."""
        if self._checking is not None and drop:
            self._checking.checks = 2 * self.max_checks
        self._checking = None
