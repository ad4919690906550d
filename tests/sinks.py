"""Sinks the tests read a run's decision steps from."""

from __future__ import annotations

from sumoshield.runtime.loop import NullSink, StepRecord


class Masks(NullSink):
    """The shield's allowed set at each decision step of a run."""

    def __init__(self) -> None:
        self.allowed: list[int] = []

    def record(self, step: StepRecord) -> None:
        assert step.verdict is not None
        self.allowed.append(step.verdict.allowed)
