"""The paper's gridworld case study: the treasure experiment of Table 2.

* :mod:`~sumoshield.gridworld.policy` — the stochastic robot and kid.
* :mod:`~sumoshield.gridworld.correction` — delayed shields and corrective actions.
* :mod:`~sumoshield.gridworld.experiment` — plays in lockstep, per-play totals.
"""
