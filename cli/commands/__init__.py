"""One module per command noun; each exposes ``register(app)``."""
