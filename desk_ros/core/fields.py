# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Typed, checked access to JSON objects: every failure names the file and the field.

The model manifest's validator (:mod:`desk_ros.core.manifest_parse`) and the segment events'
parser (:func:`desk_ros.core.segments.parse_segment_event`) read their JSON through it.
"""

from __future__ import annotations

import math
from typing import Any, NoReturn, Optional

import numpy as np

from desk_ros.core.errors import CoreError, ModelError

__all__ = ['Fields', 'finite', 'refuse_constant', 'shorten', 'whole']


class Fields:
    """Typed access to one JSON object; each failure names where it came from and the field.

    ``where`` is the file (or topic) the JSON came from, ``name`` the object's path in it;
    a failure raises ``error`` (a model file's: :class:`ModelError`), and so do the objects
    :meth:`object` returns.
    """

    def __init__(
        self,
        data: Any,
        where: str,
        *,
        name: str,
        kind: type = dict,
        error: type[CoreError] = ModelError,
    ):
        self.data, self.where, self.name, self.error = data, where, name, error
        if not isinstance(data, kind):
            self.fail(
                '', f'expected a JSON {"object" if kind is dict else "array"}, got {_kind(data)}'
            )

    def fail(self, key: str, problem: str) -> NoReturn:
        field_name = f'{self.name}.{key}' if key and not key.startswith('[') else self.name + key
        raise self.error(f'{self.where}: field {field_name!r} {problem}')

    def only(self, keys: set) -> None:
        unknown = sorted(set(self.data) - keys)
        missing = sorted(keys - set(self.data))
        if unknown:
            self.fail('', f'has unknown fields {unknown}')
        if missing:
            self.fail('', f'lacks fields {missing}')

    def get(self, key: str, optional: bool) -> Any:
        value = self.data.get(key)
        if value is None and not optional:
            self.fail(key, 'is missing or null')
        return value

    def object(self, key: str, optional: bool = False) -> Optional['Fields']:
        value = self.get(key, optional)
        return (
            None
            if value is None
            else Fields(value, self.where, name=f'{self.name}.{key}', error=self.error)
        )

    def list(self, key: str, shortest: int, longest: int) -> list[object]:
        value = self.get(key, False)
        if not isinstance(value, list):
            self.fail(key, f'expected an array, got {_kind(value)}')
        if not shortest <= len(value) <= longest:
            self.fail(
                key,
                f'has {len(value)} items, expected {shortest}'
                + (f' to {longest}' if longest != shortest else ''),
            )
        return value

    def string(
        self, key: str, choices: Optional[tuple[str, ...]] = None, longest: int = 100_000
    ) -> str:
        value = self.get(key, False)
        if not isinstance(value, str) or len(value) > longest:
            self.fail(key, f'expected a string, got {_kind(value)}')
        if choices is not None and value not in choices:
            self.fail(key, f'is {value!r}, expected one of {list(choices)}')
        return value

    def strings(self, key: str, shortest: int, longest: int) -> tuple[str, ...]:
        values = self.list(key, shortest, longest)
        if not all(isinstance(v, str) and 0 < len(v) <= 200 for v in values):
            self.fail(key, 'expected non-empty strings')
        return tuple(values)

    def digest(self, key: str) -> str:
        value = self.string(key)
        if len(value) != 64 or any(c not in '0123456789abcdef' for c in value):
            self.fail(key, 'expected a SHA-256 as 64 lower-case hex digits')
        return value

    def boolean(self, key: str) -> bool:
        value = self.get(key, False)
        if not isinstance(value, bool):
            self.fail(key, f'expected true or false, got {_kind(value)}')
        return value

    def integer(self, key: str, *, low: int, high: int, optional: bool = False) -> Optional[int]:
        value = self.get(key, optional)
        return None if value is None else whole(value, self, key=key, low=low, high=high)

    def number(
        self, key: str, *, low: float, high: float, optional: bool = False
    ) -> Optional[float]:
        value = self.get(key, optional)
        return None if value is None else finite(value, self, key=key, low=low, high=high)

    def numbers(self, key: str, length: int, *, low: float, high: float) -> tuple[float, ...]:
        return tuple(
            finite(v, self, key=f'{key}[{i}]', low=low, high=high)
            for i, v in enumerate(self.list(key, length, length))
        )

    def matrix(self, key: str, *, rows: int, cols: int, low: float, high: float) -> np.ndarray:
        out = []
        for i, row in enumerate(self.list(key, rows, rows)):
            if not isinstance(row, list) or len(row) != cols:
                self.fail(f'{key}[{i}]', f'expected an array of {cols} numbers')
            out.append(
                [
                    finite(v, self, key=f'{key}[{i}][{j}]', low=low, high=high)
                    for j, v in enumerate(row)
                ]
            )
        return np.array(out)

    def text_map(self, key: str) -> dict[str, str]:
        value = self.get(key, False)
        if (
            not isinstance(value, dict)
            or len(value) > 200
            or not all(
                isinstance(k, str) and isinstance(v, str) and len(v) <= 10_000
                for k, v in value.items()
            )
        ):
            self.fail(key, 'expected an object of at most 200 string values')
        return dict(value)


def whole(value: Any, fields: Fields, *, key: str, low: int, high: int) -> int:
    """Return ``value`` (``fields``' item ``key``) as an integer from ``low`` to ``high``."""
    if isinstance(value, bool) or not isinstance(value, int):
        fields.fail(key, f'expected an integer, got {_kind(value)}')
    if not low <= value <= high:
        fields.fail(key, f'is {value}, expected {low} to {high}')
    return value


def finite(value: Any, fields: Fields, *, key: str, low: float, high: float) -> float:
    """Return ``value`` (``fields``' item ``key``) as a finite float from ``low`` to ``high``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fields.fail(key, f'expected a number, got {_kind(value)}')
    value = float(value)
    if not math.isfinite(value) or not low <= value <= high:
        fields.fail(key, f'is {value!r}, expected a finite number from {low:g} to {high:g}')
    return value


def _kind(value: Any) -> str:
    return {
        dict: 'an object',
        list: 'an array',
        str: 'a string',
        bool: 'a boolean',
        type(None): 'null',
    }.get(
        type(value),
        f'the number {value!r}' if isinstance(value, (int, float)) else type(value).__name__,
    )


def refuse_constant(name: str) -> NoReturn:
    """Refuse JSON's non-standard NaN and Infinity (``json.loads(parse_constant=...)``)."""
    raise CoreError(f'{name} is not a JSON number')


def shorten(text: str, limit: int = 300) -> str:
    """Return ``text`` on one line, cut after ``limit`` characters (a library's long message)."""
    text = ' '.join(text.split())
    return text if len(text) <= limit else text[:limit] + ' ...'
