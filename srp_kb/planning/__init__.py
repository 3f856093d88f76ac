"""srp_kb.planning."""
