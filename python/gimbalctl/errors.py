"""The one exception type users meet for their own mistakes."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario (file or dict) is malformed: the message names the file, the field and what is
    allowed, on one line."""

    def __init__(self, source: str, message: str) -> None:
        super().__init__(f"{source}: {message}")
        self.source = source
