"""srp_kb.sim: the pybullet side of srp.

Robot side (sim-robot): ``client`` (SimClient), ``fetch`` (Fetch and fetch.urdf), ``bodies``
(compounds from catalog parts), ``world`` (World.from_scene, ground truth), ``arm`` (IK and
joint motion), ``manipulation`` (pick, place), ``faults`` (FaultInjection).
Sensing side (sim-sense): ``camera``, ``detector``, ``occupancy``, ``navigation``, ``drawing``.
Shared: ``clock`` (SimClock), ``primitive`` (PrimitiveResult).
"""
