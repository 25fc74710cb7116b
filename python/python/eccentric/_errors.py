"""The exceptions of ``eccentric`` (raised by its native module)."""

from __future__ import annotations

from typing import Optional

__all__ = ["ScenarioError", "SweepError", "ConfigError", "IdentifyError"]


class ScenarioError(ValueError):
    """A scenario that cannot be read or is not valid.

    ``str(error)`` is the message ``eccentric check`` prints after ``error:``, such as
    ``x.toml:9:11: plant.inertia: must be positive, got -0.0022``.

    Attributes:
        path: the file (``"<string>"`` or ``"<dict>"`` for a scenario given as text or a dict).
        line, column: 1-based position of the offending value (``None`` if the file could
            not be read at all). For a dict, the position in its TOML rendering.
        field: the field's path, as ``controller[0].kv`` (``None`` if unreadable).
        reason: what is wrong, without the position.
    """

    def __init__(
        self,
        message: str,
        path: str,
        line: Optional[int] = None,
        column: Optional[int] = None,
        field: Optional[str] = None,
        reason: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.path = path
        self.line = line
        self.column = column
        self.field = field
        self.reason = reason

    def __reduce__(self):  # picklable across processes (Dask workers)
        return (
            type(self),
            (str(self), self.path, self.line, self.column, self.field, self.reason),
        )


class SweepError(ValueError):
    """A sweep refused before any run: an axis whose path or values do not fit the
    scenario, a bad shard or seed count, or a point the scenario refuses. The message is
    the one ``eccentric sweep`` prints, naming the option (``--set controller.aec.gamma=-1``)
    and the point."""


class ConfigError(ValueError):
    """A compensator parameter refused by the core's validation.

    Attributes:
        field: the parameter's name, as the constructor's keyword (``"kv"``).
    """

    def __init__(self, message: str, field: str) -> None:
        super().__init__(message)
        self.field = field

    def __reduce__(self):
        return (type(self), (str(self), self.field))


class IdentifyError(ValueError):
    """A drive log that cannot be identified: unreadable, a missing column, a bad value
    at a place in the file, or rows that do not support the fit (too short, one
    direction only). ``str(error)`` is the message ``eccentric identify`` prints.

    Attributes:
        path: the log (``"<DataFrame>"`` for a DataFrame).
        line, column: 1-based place of the bad value, or ``None`` for the file as a whole.
    """

    def __init__(
        self, message: str, path: str, line: Optional[int] = None, column: Optional[int] = None
    ) -> None:
        super().__init__(message)
        self.path = path
        self.line = line
        self.column = column

    def __reduce__(self):
        return (type(self), (str(self), self.path, self.line, self.column))
