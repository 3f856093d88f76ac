"""srp_kb: the core library of srp (Semantic Robot Programming).

Sub-packages: ``scene`` (scene files, catalog, scene graphs), ``kb`` (the RDF knowledge
base), ``planning`` (unified-planning bridge), ``sim`` (pybullet world and the Fetch),
``tasks`` (teach/do, map, find loops) and ``bench`` (the dissertation's experiments).
"""

from __future__ import annotations

__version__ = "0.1.0"
