"""The physical part of CT-Map's phi_c (seed 4.3.3: no interpenetration, no floating).

- thin objects: the touching tolerance is at most a quarter of the thinner box, so a DVD lying
  where a laptop lies interpenetrates it (with the flat 2 cm both fit inside the tolerance),
  while one stacked on the laptop's top only touches it;
- every pair: a particle is checked against every mature object and every mapped support it
  touches, not only against the neighbours of its object's best particle (a particle that
  "moved" (eq. 4.3) onto another table, and one resting on a support mapped fewer than
  ``mature_hits`` times).
"""

from __future__ import annotations

import dataclasses

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from models.ctmap import ClassTable, CTMapConfig
from models.ctmap_filter import Proposal, context
from models.ctmap_potentials import physical_log_potential
from srp_kb.scene.catalog import get_catalog

_CLASSES: list[ClassTable] = []


def _table() -> ClassTable:
    if not _CLASSES:
        _CLASSES.append(dataclasses.replace(ClassTable.from_catalog(get_catalog()), parts=None))
    return _CLASSES[0]


thin = st.floats(0.012, 0.03)  # the catalog's flat objects: 1.2 cm (knife) to 2 cm (laptop, remote)


@settings(max_examples=40, deadline=None)
@given(thin, thin, st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-3.1, 3.1))
def test_a_thin_object_inside_another_interpenetrates_and_one_on_top_only_touches(h_a, h_b, dx, dy, yaw) -> None:
    size_a = torch.tensor([0.19, 0.135, h_a])
    size_b = torch.tensor([0.33, 0.23, h_b])
    table = torch.tensor([1.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    laptop = torch.tensor([1.0, 2.0, 0.74, 0.0, 0.0, yaw])
    nb_pose = torch.stack([laptop, laptop, table])  # row 0 (the DVD's own best particle) is masked out
    nb_size = torch.stack([size_a, size_b, torch.tensor([1.2, 0.8, 0.74])])
    mask = torch.tensor([[False, True, True], [True, False, True], [True, True, False]])
    args = (nb_pose, nb_size, mask, torch.tensor([False, False, False]), 0.02, 0.035, 4.0)

    def dvd_at(z: float, share: float | None) -> float:
        pose = torch.stack([torch.tensor([1.0 + dx, 2.0 + dy, z, 0.0, 0.0, yaw]), laptop, table])[:, None]
        return float(physical_log_potential(pose, nb_size[:, None], *args, thin_share=share)[0, 0])

    assert dvd_at(0.74 + h_b, 0.25) > -1e-4  # on the laptop's top: neither floating nor penetrating
    assert dvd_at(0.74, 0.25) < -0.1         # where the laptop lies: part of one is inside the other
    # the flat 2 cm tolerance reads two thin boxes (<= 3 cm) that overlap by their heights as touching
    assert dvd_at(0.74, None) > dvd_at(0.74, 0.25)


def _context(ct: ClassTable, cfg: CTMapConfig, pose: torch.Tensor, cls: torch.Tensor, best_pose: torch.Tensor,
             best_cls: torch.Tensor, hits: torch.Tensor) -> torch.Tensor:
    N, M = cls.shape
    C = len(ct.names)
    prop = Proposal(torch.zeros(N, M), torch.ones(N, N), torch.full((N, C), 1.0 / C), torch.ones(N, M, 6), 0.0,
                    torch.zeros(N, M, dtype=torch.bool), torch.zeros(N, dtype=torch.bool), torch.zeros(N, 0, dtype=torch.bool),
                    best_pose, best_cls, torch.zeros(N, C))
    return context(cfg, ct, pose, cls, prop, hits, torch.zeros(N, N, 3), torch.zeros(N, N))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 5), st.floats(-0.3, 0.3), st.floats(-0.2, 0.2), st.floats(2.5, 4.0))
def test_a_particle_is_checked_against_every_object_it_touches(coffee_hits, mx, my, far) -> None:
    """A coke's track on a coffee table mapped ``coffee_hits`` (< mature) times; three of its
    particles: where it stands, moved onto a free spot of a table ``far`` metres away, and moved
    onto a mug standing on that table (both mature, neither a neighbour of the coke's best particle)."""
    ct = _table()
    cfg = CTMapConfig()
    idx = [ct.index(c) for c in ("Coke", "CoffeeTable", "Table", "Cup")]
    best_cls = torch.tensor(idx)
    cup = (far + mx, my)
    best_pose = torch.tensor([[0.0, 0.0, 0.45, 0, 0, 0], [0.0, 0.0, 0.0, 0, 0, 0], [far, 0.0, 0.0, 0, 0, 0],
                              [cup[0], cup[1], 0.74, 0, 0, 0]])
    hits = torch.tensor([10.0, float(coffee_hits), 10.0, 10.0])
    free = (far - 0.45 if mx > 0 else far + 0.45, -my)
    coke = torch.tensor([[0.0, 0.0, 0.45, 0, 0, 0], [free[0], free[1], 0.74, 0, 0, 0], [cup[0], cup[1], 0.74, 0, 0, 0]])
    pose = torch.cat([coke[None], best_pose[1:, None].expand(3, 3, 6)])
    cls = best_cls[:, None].expand(4, 3)
    phys = dataclasses.replace(cfg, use_cooccurrence=False)
    stay, moved_free, moved_cup = _context(ct, phys, pose, cls, best_pose, best_cls, hits)[0].tolist()
    assert abs(stay) < 1e-4 and abs(moved_free) < 1e-4  # each rests on a mapped support
    assert moved_cup < -0.3                             # inside the cup's track
    old = dataclasses.replace(phys, physical_all=False)
    stay0, free0, cup0 = _context(ct, old, pose, cls, best_pose, best_cls, hits)[0].tolist()
    assert stay0 < -1.0 and free0 < -1.0 and abs(cup0 - free0) < 1e-4  # Gamma(i) alone: neither the support nor the cup
