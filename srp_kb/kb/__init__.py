"""srp_kb.kb."""
