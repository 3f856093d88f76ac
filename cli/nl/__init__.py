"""The language front end: a lark grammar for requests, and grounding of the words it finds
to ontology classes (SKOS labels) and then to knowledge-base instances."""

from cli.nl.parse import ParsedRequest, parse_request

__all__ = ["ParsedRequest", "parse_request"]
