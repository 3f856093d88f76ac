"""The RDF knowledge base: objects, relation observations (GOP memories) and tasks.

``KnowledgeBase.embedded(path)`` opens an Oxigraph store on disk; ``KnowledgeBase.remote
(query_url, update_url=None)`` talks to any SPARQL 1.1 server. The RDF layout is in
:mod:`srp_kb.kb.terms` and :mod:`srp_kb.kb.records`; docs/internals.md has the API.
"""

from __future__ import annotations

from srp_kb.kb.base import KnowledgeBase, Txn
from srp_kb.kb.queries import QueryResult
from srp_kb.kb.records import (
    GOP_RELATIONS,
    SCENE_TO_GOP,
    ObjectRecord,
    PairMemory,
    RelationObservation,
    TaskRecord,
)

__all__ = [
    "GOP_RELATIONS", "SCENE_TO_GOP", "KnowledgeBase", "ObjectRecord", "PairMemory", "QueryResult",
    "RelationObservation", "TaskRecord", "Txn",
]
