"""srp_kb.scene."""
