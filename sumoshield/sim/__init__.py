"""The SUMO-facing layer: scenarios, network geometry, snapshots and the session.

Everything above this package (game abstraction, runtime loop) talks to SUMO only
through :class:`sumoshield.sim.session.Simulator`.
"""
