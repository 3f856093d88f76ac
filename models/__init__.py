"""Pyro inference programs of srp: digest, ctmap, gop, slim and shared kernels."""
