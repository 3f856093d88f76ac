"""The language front end: a lark grammar for the forms it covers, a second pass from the
action lexicon (ontology/lexicon.ttl) for the rest, grounding of the words to ontology classes
(SKOS labels), a confidence on every reading, and a decision that never acts on a guess."""

from cli.nl.parse import ParsedRequest, parse_request
from cli.nl.understand import NotSure, Understanding, decide, understand

__all__ = ["NotSure", "ParsedRequest", "Understanding", "decide", "parse_request", "understand"]
