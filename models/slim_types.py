"""The settings and data types of SLiM (seed 5.4): config, tracked objects, observations."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SlimConfig:
    """Settings of the SLiM filter; potentials of eq. 5.2, edge threshold of 5.4.1."""

    num_particles: int = 100
    p_tp: float = 0.8
    p_fp: float = 0.05
    p_tn: float = 0.95
    p_fn: float = 0.3  # 1 - the detector's mean P_TP inside E (srp_kb.sim.detector: 0.95, falling to half at the range)
    edge_threshold: float = 0.2
    reinvigorate: float = 0.05  # fraction of each object's particles replaced per step
    reinvigorate_related: float = 0.7  # of those, the share drawn around related objects
    motion_sigma: float = 0.03  # m per step, targets and dynamic landmarks
    bearing_margin: float = 0.04  # rad, around a detection's bearing interval
    range_tolerance: float = 0.5  # m, around a detection's range
    footprint_margin: float = 0.05  # m, phi_In / phi_On tolerance
    proximity_sigma: float = 0.3  # m, plus half the two objects' mean extents
    detection_proposals: float = 0.1  # share of particles proposed inside an unexplained detection
    context: bool = True  # False: UDS, eq. 5.3 omitted
    context_points: int = 16  # C representatives of each neighbour in the context potential
    #: m: a neighbour's belief lends context (eq. 5.3) and reinvigoration only once localised
    #: (weighted spread below this, or pinned); a belief still spread over the rooms carries no
    #: location, and its particles would only imprint sampling noise that the objects then
    #: reinforce in each other until all of them clump at one random spot
    localised_spread: float = 1.0
    #: weight reinvigorated particles by the negative information of the past views that
    #: covered them (P_FN / P_TN per view), so that fresh particles do not refill searched space
    view_memory: bool = True
    #: weight of the reinvigorated particles of an object anchored by its own evidence (a
    #: detection or a landmark prior), relative to its surviving particles: the probability
    #: that it moved since, per step, is about reinvigorate * this
    anchored_fresh_weight: float = 0.05
    #: a localised object takes a detection only with this much of its mass inside the box
    association_gate: float = 0.0
    #: an anchor's evidence is capped at this many detections' worth (log P_TP / P_FP each), so
    #: that a long-confirmed false positive still decays within a few views that refute it
    evidence_cap: float = 2.0
    #: bearing bins of the depth profile of each camera pose (E of eq. 5.2)
    profile_bins: int = 128
    #: run the step as one compiled kernel (models/slim_fused.py, numba); False: the batched
    #: torch reference (the same model and draws; 15-35 us of dispatch on each of ~300 ops)
    fused: bool = True
    #: m, how deep into E a view sees into an open container (a box): a particle of an object
    #: that may lie inside one (``SlimObject.hides``), in the footprint of a located container
    #: (``SlimObject.container``), takes P_FN (eq. 5.2) and the view memory only from views
    #: whose camera stands within this distance. Measured on the pybullet Fetch (search posture,
    #: head camera 1.43 m, above the rim; a coke in the lounge's boxes, twelve bearings): its
    #: visible fraction falls from 0.6-1.0 at 0.7 m to 0.4-0.5 at 1.1 m and 0.3-0.4 at 1.5 m,
    #: the detector's P_TP from ~0.8 to ~0.55 and ~0.3; 1.15 m keeps P_TP >= ~0.55
    container_depth: float = 1.15
    #: P_FN of eq. 5.2 between E's depth and ``SlimObject.far_m`` (the detector's full range):
    #: a graded miss, used by ``SlimFilter.memory_log_posterior``. The detector's P_TP there falls
    #: from ~0.7 to ~0.5 of tp_max 0.95 before occlusion (srp_kb.sim.detector); 0.5 is on the safe side
    p_fn_far: float = 0.5
    #: True: the target's refreshed posterior (:meth:`SlimSampling.memory_log_posterior`) takes its context
    #: as 5.4.1's prior over (neighbour, relation) (:mod:`models.slim_prior`: each relation's place normalised
    #: on the map and weighted by B(R_ij = r), every located neighbour with any relation mass, no edge
    #: threshold) instead of eq. 5.3's product over neighbours, which counts a place once per neighbour that
    #: relates to it and loses a neighbour's place at the threshold. Off by default: measured on the pybullet
    #: Fetch (docs/benchmarks.md "Round 9 (14s)") the odds form kept the coke's counter box on the familiar
    #: lounge (seed 3: 6 views, the product 42 and a fail) but lost the empty-KB lounge find (3 fails in 14 seeds
    #: against the product's 19/20) and the familiar pringles (a found-check at the cabinet, not the prior)
    context_mix: bool = False
    #: the form of that context (:func:`models.slim_prior.relation_mixture`): "share" (5.4.1's mixture, each
    #: place B(R_ij = r) of the related share) or "odds" (eq. 5.3's product to first order: each place its odds
    #: B(R_ij = r) / B(Disjoint) against the room's 1, overlapping places adding instead of multiplying)
    context_form: str = "odds"
    #: lambda of :mod:`models.slim_floor`: the share of the target's refreshed prior kept from the ontology's
    #: B(R_ij) (GOP with no memories) when memories informed GOP, the prior probability that the memory does not
    #: say where the object is now (``SlimFilter.set_floor``). Off (0) by default: on the familiar lounge (10-visit
    #: srp map KB, seeds 0-4) 0.25 made the coke faster (14.6 s time_all against 122.9 without, 23.5 uninformed)
    #: and lost the pringles (3 budget fails) and the DVD (1); 0.1 lost both too (docs/benchmarks.md "Round 8 (14)")
    memory_floor: float = 0.0
    #: landmarks of one class localised onto one physical object (overlapping footprints) lend the target's
    #: refreshed prior one potential between them, each with exponent 1 / k in eq. 5.3's product
    #: (:mod:`models.slim_alias`): the two lounge boxes' tracks on one box are one piece of evidence, not two.
    #: Off by default: on, the empty-KB lounge find was 20/20 (off: 19/20, seeds 0-19), but the familiar lounge's
    #: informed coke lost seed 9 (budget, 60 views; off: 12 views), so informed was slower than uninformed
    #: (45.9 against 21.9 s over seeds 0-9); docs/benchmarks.md "Round 10, integration" (search chapter)
    merge_aliases: bool = False
    #: a target that may lie in an open container (``SlimObject.may_box``) is, at each map cell, inside one of the
    #: containers no track has located yet with the probability q(x) of :mod:`models.slim_unlocated` (eq. 5.2's miss
    #: marginalised over that hypothesis: inside a box only views within ``container_depth`` see it); False: every
    #: view whose E holds the cell counts a full miss there. On by default since round 11 (15g2), with the sampler
    #: as GOP's production inference (GopConfig(gibbs_objects=12)): 19/20 on seeds 0-19 against 18/20 without; with
    #: loopy BP it cost two seeds of 40 (37/40 against 39/40; docs/benchmarks.md, GOP chapter, round 11)
    unlocated_boxes: bool = True
    #: eq. 5.3's product in the target's refreshed prior takes a located open container and the neighbour it stands
    #: on as one chain (:mod:`models.slim_chain`): inside the container only In(o_i, container) weighs a place, the
    #: supporter's On potential only the rest of its footprint, so "in the box" is not counted a second time as
    #: "on the table" (5.4.1's relation hypotheses are mutually exclusive). On by default since round 11 (15g2):
    #: with the sampler the familiar lounge's informed coke lost seed 3 without it (61 views, budget; with it 8)
    chain_supports: bool = True


@dataclass(frozen=True)
class SlimObject:
    """A tracked object: id, class, size (x, y, z), detection range (m), whether it is pinned;
    ``hides``: small enough to lie inside an open container; ``container``: an open container;
    ``far_m``: the detector's full range (the graded miss band beyond E)."""

    id: str
    cls: str
    size: tuple[float, float, float]
    range_m: float
    pinned: bool = False
    hides: bool = False
    container: bool = False
    #: m, the detector's full range beyond E (``range_m``): misses there count with
    #: ``SlimConfig.p_fn_far`` in the negative-evidence posterior; 0: none
    far_m: float = 0.0
    #: small enough to lie inside an open container among the tracked objects (the refreshed posterior's
    #: hypothesis "inside a container not yet located", ``SlimConfig.unlocated_boxes``)
    may_box: bool = False


@dataclass(frozen=True)
class SeenDetection:
    """One detection in world terms: class, bearing interval (rad, world frame), range (m)."""

    cls: str
    bearing_lo: float
    bearing_hi: float
    range_m: float | None


@dataclass(frozen=True)
class SlimObservation:
    """The camera's 2-D pose and field of view at time t, and what was detected (z_t)."""

    cam_xy: tuple[float, float]
    cam_yaw: float
    hfov: float
    detections: tuple[SeenDetection, ...] = ()
