"""A container and its supporter as one chain (models.slim_chain): in the target's refreshed prior a box
standing on a table counts In(box) inside the box and the table's On only on the rest of the table top,
not their product at the box."""

from __future__ import annotations

import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st

from models.gop import R_DISJOINT, R_IN, R_ON, R_PROX
from models.search_map import MapRoom, SearchMap
from models.slim import SlimConfig, SlimFilter, SlimObject, SlimObservation
from models.slim_chain import supported_containers

ROOMS = [MapRoom("a", "Kitchen", ((0, 0), (12, 0), (12, 6), (0, 6)))]
WALLS = [((0, 0), (12, 0)), ((12, 0), (12, 6)), ((12, 6), (0, 6)), ((0, 6), (0, 0))]
SMAP = SearchMap.build(ROOMS, WALLS, [])
COKE = (0.06, 0.06, 0.12)


def _filter(box: tuple | None, table: tuple | None, box_size: tuple, table_size: tuple, b_in: float, b_on: float,
            chain: bool, prox: float = 0.0) -> tuple[SlimFilter, torch.Tensor]:
    """The target's refreshed log prior (the context's part, mean 0) with a pinned box at ``box`` and a pinned
    table at ``table`` (either None: not tracked); B(In(coke, box)) = b_in, B(On(coke, table)) = b_on, B(Prox) =
    ``prox`` for both (0: each neighbour's potential is its In / On place and Disjoint alone)."""
    objs = [SlimObject("coke", "Coke", COKE, 1.5)]
    places = []
    if box is not None:
        objs.append(SlimObject("box", "Box", (*box_size, 0.12), 3.0, pinned=True, container=True))
        places.append((box, R_IN, b_in))
    if table is not None:
        objs.append(SlimObject("table", "Table", (*table_size, 0.7), 3.0, pinned=True))
        places.append((table, R_ON, b_on))
    n = len(objs)
    rel = torch.zeros(n, n, 6)
    rel[..., R_DISJOINT] = 1.0
    for k, (_, r, b) in enumerate(places, start=1):
        rel[0, k] = 0.0
        rel[0, k, r], rel[0, k, R_PROX], rel[0, k, R_DISJOINT] = b, prox, 1.0 - prox - b
    f = SlimFilter(objs, SMAP, rel, torch.ones(n, 1), SlimConfig(chain_supports=chain), seed=0)
    for k, (xy, _, _) in enumerate(places, start=1):
        f.set_prior(k, xy, 0.0)
    f.step(SlimObservation((0.0, 0.0), 0.0, 0.0, ()))
    g = f.memory_log_posterior(0)
    ok = torch.isfinite(g)
    return f, g[ok] - f._cell_logp[0][ok]


def _cells(f: SlimFilter, centre: tuple, half: tuple) -> torch.Tensor:
    """Which finite cells' centres lie inside the footprint (half sizes ``half``) at ``centre``."""
    g = f.memory_log_posterior(0)
    xy = f._cells_xy[torch.isfinite(g)]
    return ((xy - torch.tensor(centre)).abs() <= torch.tensor(half)).all(1)


@settings(max_examples=3, deadline=None)
@given(b_in=st.floats(0.3, 0.7), b_on=st.floats(0.25, 0.5), bx=st.floats(-0.4, 0.4), by=st.floats(-0.2, 0.2),
       w=st.floats(0.25, 0.4), tx=st.floats(3.0, 8.0))
@example(b_in=0.47, b_on=0.43, bx=0.3, by=0.0, w=0.3, tx=3.0)
def test_the_prior_in_the_box_is_the_one_neighbour_in_prior(b_in: float, b_on: float, bx: float, by: float,
                                                              w: float, tx: float) -> None:
    """A box of generated size on a generated place of a table: inside the box the chained prior's log ratio to
    the far floor is the one-neighbour In prior's (box alone), not its sum with the table's On (the product);
    on the table top outside the box it is the table-alone prior's; the product exceeds the chain at the box
    (no Proximity mass, so that each neighbour's potential is its In / On place alone; the chain keeps a
    supporter's Proximity and Disjoint terms everywhere; both relations above the edge threshold 0.2, so that
    both neighbours lend context).
    """
    table, t_half = (tx, 3.0), (0.8, 0.5)
    box, b_half = (tx + bx, 3.0 + by), (w / 2, w / 2)
    f, chain = _filter(box, table, (w, w), (1.6, 1.0), b_in, b_on, True)
    _, product = _filter(box, table, (w, w), (1.6, 1.0), b_in, b_on, False)
    _, box_only = _filter(box, None, (w, w), (1.6, 1.0), b_in, b_on, True)
    _, table_only = _filter(None, table, (w, w), (1.6, 1.0), b_in, b_on, True)
    far = _cells(f, (11.0, 5.5), (0.4, 0.4))  # a floor cell far from both
    in_box = _cells(f, box, b_half)
    margin = f.config.footprint_margin + 2 * f.map.resolution
    outside_box = ((f._cells_xy[torch.isfinite(f.memory_log_posterior(0))] - torch.tensor(box)).abs()
                   > torch.tensor(b_half) + margin).any(1)
    on_top = _cells(f, table, t_half) & outside_box
    assert bool(in_box.any()) and bool(on_top.any()) and bool(far.any())

    def rel(g: torch.Tensor, cells: torch.Tensor) -> torch.Tensor:
        return g[cells] - g[far].mean()

    assert torch.allclose(rel(chain, in_box), rel(box_only, in_box), atol=1e-3)
    assert torch.allclose(rel(chain, on_top), rel(table_only, on_top), atol=1e-3)
    assert torch.allclose(rel(product, in_box), rel(box_only, in_box) + rel(table_only, in_box), atol=1e-3)
    assert float(rel(product, in_box).min()) > float(rel(chain, in_box).max()) + 1.0


@settings(max_examples=3, deadline=None)
@given(b_in=st.floats(0.3, 0.7), b_on=st.floats(0.25, 0.5), tx=st.floats(6.5, 10.0))
def test_a_box_off_the_table_keeps_the_product(b_in: float, b_on: float, tx: float) -> None:
    """A box standing apart from the table is no chain: the prior is eq. 5.3's plain product either way."""
    chain = _filter((2.0, 2.0), (tx, 3.5), (0.3, 0.3), (1.6, 1.0), b_in, b_on, True, 0.05)[1]
    product = _filter((2.0, 2.0), (tx, 3.5), (0.3, 0.3), (1.6, 1.0), b_in, b_on, False, 0.05)[1]
    assert torch.allclose(chain, product, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 10_000))
def test_which_container_stands_on_which_neighbour(n: int, seed: int) -> None:
    """``supported_containers`` against the plain definition: f is a container, its mean within e's footprint
    (+ margin), e's footprint strictly larger, e != f."""
    g = torch.Generator().manual_seed(seed)
    mean = torch.rand(n, 2, generator=g) * 2.0
    half = torch.rand(n, 2, generator=g) * 0.6 + 0.05
    container = torch.rand(n, generator=g) < 0.5
    nbr = torch.randperm(n, generator=g)
    got = supported_containers(mean, half, container, nbr, 0.05)
    for e in range(n):
        for q in range(n):
            a, b = int(nbr[e]), int(nbr[q])
            want = (a != b and bool(container[b]) and float(half[a].prod()) > float(half[b].prod())
                    and all(abs(float(mean[b, k] - mean[a, k])) <= float(half[a, k]) + 0.05 for k in range(2)))
            assert bool(got[e, q]) == want
