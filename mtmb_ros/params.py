"""Building validated parameter dataclasses from plain mappings (the config file's sections).

Every field is checked against the type of its default before the dataclass is built, so that a malformed value
gives a ``ValueError`` naming the section, the key, the value and what was expected (never a bare ``TypeError``
from deep inside): a bool default takes a bool, an int default an int, a float default a finite number, a str
default a string, a tuple of numbers a list of that many finite numbers, a tuple of strings a list of strings, a
dict default a mapping. Fields whose default is ``None`` are left to the dataclass's ``validate()``.
"""

from dataclasses import Field, fields, MISSING
import math
from typing import Any, ClassVar, Dict, Protocol, Type, TypeVar


class Params(Protocol):
    """A parameter dataclass: its fields, and a ``validate()`` that raises on a bad combination of values."""

    __dataclass_fields__: ClassVar[Dict[str, 'Field[Any]']]

    def validate(self) -> None:
        """Raise ``ValueError`` if the parameters are not valid together."""


P = TypeVar('P', bound=Params)


def show(value: object, limit: int = 80) -> str:
    """Return ``repr(value)``, cut to ``limit`` characters (messages stay one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def is_number(v: object) -> bool:
    """Return True for an int or float that is not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _default(f: 'Field[Any]') -> Any:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return None


def check_value(section: str, name: str, default: Any, value: Any) -> Any:
    """Return ``value`` converted to the type of ``default``; ``ValueError`` naming the key if it cannot be."""
    where = f'{section}.{name}'

    def bad(expected: str) -> ValueError:
        return ValueError(f'{where}: expected {expected}, got {show(value)}')
    if default is None:
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad('true or false')
        return value
    if isinstance(default, int):
        if not isinstance(value, int) or isinstance(value, bool):
            raise bad('an integer')
        return value
    if isinstance(default, float):
        if not is_number(value) or not math.isfinite(value):
            raise bad('a finite number')
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise bad('a string')
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            raise bad('a list')
        if default and all(is_number(v) for v in default):
            if len(value) != len(default) or not all(is_number(v) and math.isfinite(v) for v in value):
                raise bad(f'a list of {len(default)} finite numbers')
            return tuple(float(v) for v in value)
        if default and all(isinstance(v, str) for v in default):
            if not all(isinstance(v, str) for v in value):
                raise bad('a list of strings')
        return tuple(value)
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise bad('a mapping')
        return dict(value)
    return value


def from_mapping(cls: Type[P], mapping: object, section: str) -> P:
    """Build ``cls`` from ``mapping``, rejecting unknown keys and mistyped values, then call its ``validate()``."""
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, dict):
        raise ValueError(f'{section}: expected a mapping of parameters, got {show(mapping)}')
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(str(k) for k in set(mapping) - set(known))
    if unknown:
        raise ValueError(f'unknown {section} parameters: {unknown}; known: {sorted(known)}')
    d = {name: check_value(section, name, _default(known[name]), v) for name, v in mapping.items()}
    try:
        cfg = cls(**d)
        cfg.validate()
    except (TypeError, ValueError, ArithmeticError) as e:
        msg = str(e)
        raise ValueError(msg if msg.startswith(section) else f'{section}: {msg}') from None
    return cfg
