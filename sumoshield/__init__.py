"""sumoshield: delay-resilient safety shields for SUMO traffic simulations."""

__version__ = "0.1.0"
