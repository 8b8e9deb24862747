"""Closed-loop simulations that run the same tick code as the real-time runtime."""
