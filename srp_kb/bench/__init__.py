"""srp_kb.bench."""
