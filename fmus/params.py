"""Validation support shared by the parameter dataclasses of both models.

Validation collects every problem and raises once (:class:`ParameterError`), so a user
sees all bad fields of a scenario in one go. Each problem carries the field name, the
offending value and a message, so an FMU adapter can log one message per problem.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, NamedTuple

__all__ = ["Problem", "ParameterError", "Checker", "ParamsMixin"]


class Problem(NamedTuple):
    """One invalid parameter: its name, its value and what is wrong with it."""

    field: str
    value: Any
    message: str

    def __str__(self) -> str:
        return f"`{self.field}` {self.message}, got {self.value!r}"


class ParameterError(ValueError):
    """Raised when one or more parameters are invalid.

    Attributes
    ----------
    problems : list of Problem
        Every problem found, in field order.
    """

    def __init__(self, owner: str, problems: Iterable[Problem]):
        self.owner = owner
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{len(self.problems)} invalid {owner} parameter(s):\n{lines}")


class Checker:
    """Collects :class:`Problem` records for one parameter object."""

    def __init__(self, params: Any):
        self.params = params
        self.problems: list[Problem] = []

    def _values(self, name: str) -> list[tuple[str, Any]]:
        value = getattr(self.params, name)
        if isinstance(value, (tuple, list)):
            return [(f"{name}[{i + 1}]", v) for i, v in enumerate(value)]
        return [(name, value)]

    def _add(self, field: str, value: Any, message: str) -> None:
        self.problems.append(Problem(field, value, message))

    def finite(self, *names: str) -> list[tuple[str, float]]:
        """Check that each named field (or each element) is a finite real number."""
        good = []
        for name in names:
            for field, value in self._values(name):
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    self._add(field, value, "must be a real number")
                elif not math.isfinite(value):
                    self._add(field, value, "must be finite")
                else:
                    good.append((field, float(value)))
        return good

    def positive(self, *names: str) -> None:
        """Check that each named field is finite and > 0."""
        for field, value in self.finite(*names):
            if value <= 0.0:
                self._add(field, value, "must be positive")

    def non_negative(self, *names: str) -> None:
        """Check that each named field is finite and >= 0."""
        for field, value in self.finite(*names):
            if value < 0.0:
                self._add(field, value, "must be non-negative")

    def in_range(self, name: str, low: float, high: float, *, open_high: bool = False) -> None:
        """Check ``low <= value <= high`` (or ``< high`` when ``open_high``)."""
        for field, value in self.finite(name):
            too_high = value >= high if open_high else value > high
            if value < low or too_high:
                bracket = ")" if open_high else "]"
                self._add(field, value, f"must lie in [{low}, {high}{bracket}")

    def length(self, name: str, n: int) -> bool:
        """Check that a tuple field has ``n`` elements."""
        value = getattr(self.params, name)
        if not isinstance(value, (tuple, list)) or len(value) != n:
            self._add(name, value, f"must have {n} elements")
            return False
        return True

    def boolean(self, *names: str) -> None:
        """Check that each named field is a bool."""
        for name in names:
            value = getattr(self.params, name)
            if not isinstance(value, bool):
                self._add(name, value, "must be true or false")

    def integer(self, name: str, low: int, high: int) -> None:
        """Check that a field is an int in ``[low, high]``."""
        value = getattr(self.params, name)
        if isinstance(value, bool) or not isinstance(value, int):
            self._add(name, value, "must be an integer")
        elif not low <= value <= high:
            self._add(name, value, f"must lie in [{low}, {high}]")

    def choice(self, name: str, options: tuple[str, ...]) -> None:
        """Check that a field is one of ``options``."""
        value = getattr(self.params, name)
        if value not in options:
            self._add(name, value, f"must be one of {', '.join(map(repr, options))}")

    def require(self, ok: bool, field: str, value: Any, message: str) -> None:
        """Record a problem unless ``ok``."""
        if not ok:
            self._add(field, value, message)


class ParamsMixin:
    """``validated()`` and ``replace()`` for the frozen parameter dataclasses.

    Subclasses define ``OWNER`` (used in messages) and ``problems()``.
    """

    OWNER = "model"

    def problems(self) -> list[Problem]:  # pragma: no cover - abstract
        raise NotImplementedError

    def validated(self):
        """Return ``self`` if valid, else raise :class:`ParameterError` with every problem."""
        problems = self.problems()
        if problems:
            raise ParameterError(self.OWNER, problems)
        return self

    def replace(self, **changes):
        """Return a copy with some fields changed."""
        return dataclasses.replace(self, **changes)
