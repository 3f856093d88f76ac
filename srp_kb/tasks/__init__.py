"""srp_kb.tasks."""
