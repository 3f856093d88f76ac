"""The prior of a small target over the given map: most of each room's mass on its mapped
furniture, every room keeping the mass the room prior gives it (srp_kb.tasks.search_setup)."""

from __future__ import annotations

import numpy as np
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srp_kb.scene.catalog import get_catalog
from srp_kb.scene.loader import scene_from_dict
from srp_kb.tasks.search_setup import SURFACE_SHARE, make_filter, mapped_obstacles, prepare
from tests.test_search_unseen import two_room_building


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_a_small_targets_prior_sits_on_the_furniture_and_keeps_each_rooms_mass(seed: int) -> None:
    from srp_kb.scene.loader import resolve_placements

    cat = get_catalog()
    scene = resolve_placements(scene_from_dict(two_room_building(seed)), np.random.default_rng(seed))
    setup = prepare(scene, cat, "Coke", "ihs")
    prior = setup.cell_prior
    assert prior is not None and prior.shape[1:] == setup.map.shape
    room, ok = setup.map.room, (setup.map.room >= 0) & ~setup.map.walls
    for i, o in enumerate(setup.objects):
        small = cat.get(o.cls).size_class == "small"
        f = prior[i]
        for k in range(len(setup.map.rooms)):
            cells = ok & (room == k)
            assert abs(float(f[cells].mean()) - 1.0) < 1e-3  # the room's mass is the room prior's
            if small and bool((f[cells] > 1).any()):
                share = float(f[cells & (f > 1)].sum() / f[cells].sum())
                assert abs(share - SURFACE_SHARE) < 1e-3
        if not small:
            assert bool((f == 1).all())
    # the cells raised lie on the mapped furniture (a footprint plus its margin)
    raised = prior[0] > 1
    xy = setup.map.cell_centres(*torch.nonzero(raised, as_tuple=True))
    near = torch.zeros(xy.shape[0], dtype=torch.bool)
    for o in mapped_obstacles(scene, cat):
        half = max(o.size[0], o.size[1]) / 2 ** 0.5 + 0.2
        near |= (xy - torch.tensor(o.pose[:2])).norm(dim=1) <= half + 0.2
    assert bool(near.all())
    # the filter's initial particles follow it: most of the target's particles on furniture
    filt = make_filter(setup, "ihs", "unknown", seed)
    r, c, _ = setup.map.cells(filt.particles[0])
    assert float(raised[r, c].float().mean()) > 0.5


def test_the_uninformed_search_keeps_the_uniform_room_prior() -> None:
    cat = get_catalog()
    scene = scene_from_dict(two_room_building(3))
    assert prepare(scene, cat, "Coke", "uds").cell_prior is None
