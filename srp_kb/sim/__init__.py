"""srp_kb.sim."""
