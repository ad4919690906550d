"""The error hierarchy: one root, specific subclasses.

The CLI turns every :class:`SumoShieldError` into one line on stderr and exit
status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class SumoShieldError(Exception):
    """Root of every error sumoshield raises on purpose."""


class ConfigError(SumoShieldError):
    """A configuration file (scenario, shield spec, sweep) is invalid.

    The message names the file and the key, says what is allowed and what was
    found, in the shape "The 'delay_steps' parameter of scenario intersection.toml
    must be an int in [0, 8]. Got -1 instead."
    """


class ArtifactError(SumoShieldError):
    """A shield artifact is missing, corrupt, truncated or does not match."""


class MemoryBudgetError(SumoShieldError):
    """A synthesis request would not fit in the allowed memory."""


class SimulationError(SumoShieldError):
    """SUMO failed or reported something the harness cannot continue from."""


class AgentError(SumoShieldError):
    """A controller of the ego (``run --agent``, ``RunConfig(agent=...)``) cannot be
    loaded, raised, or proposed something that is not an action (NaN, out of range,
    not a number); the message names the controller and the value."""
