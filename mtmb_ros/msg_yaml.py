"""Message <-> dict / YAML conversion and interface type lookup (what rosidl_runtime_py does, absent on PyPI).

Built on the generated classes' own introspection: ``get_fields_and_field_types()`` for names and
``SLOT_TYPES`` (rosidl_parser definitions) for the element types of nested messages and arrays. Handles
nested messages, bounded/unbounded sequences and fixed arrays (Python lists, ``array.array`` and numpy arrays
as the generated code stores them), ``byte``/``octet`` values (as ints), strings, bools and numbers.
Errors are :class:`ConversionError` with a message naming the field path, for one-line CLI reports.
Used by the CLI (``mtmb topic``, ``service``, ``interface``) and the bag player (:mod:`mtmb_ros.bag.ros`),
hence below both.
"""

import array
import importlib
from typing import Any, Dict, Optional, Tuple

from rosidl_parser import definition as rdef
import yaml


class ConversionError(ValueError):
    """A type name, YAML text or dict that does not fit the message."""


_INT_RANGES = {'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1), 'char': (0, 2 ** 8 - 1),
               'int16': (-2 ** 15, 2 ** 15 - 1), 'uint16': (0, 2 ** 16 - 1),
               'int32': (-2 ** 31, 2 ** 31 - 1), 'uint32': (0, 2 ** 32 - 1),
               'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1)}
_FLOAT_TYPES = {'float', 'double', 'long double'}
_KINDS = ('msg', 'srv', 'action')


def split_type(type_name: str) -> Tuple[str, str, str]:
    """Split 'pkg/msg/Name' (or 'pkg/Name', meaning msg) into (pkg, kind, Name); raise ConversionError."""
    parts = type_name.strip().split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or parts[1] not in _KINDS or not all(p.isidentifier() for p in (parts[0], parts[2])):
        raise ConversionError(f"invalid type name '{type_name}' (expected pkg/msg/Name or pkg/srv/Name)")
    return parts[0], parts[1], parts[2]


def get_interface(type_name: str) -> Any:
    """Return the generated class of 'pkg/msg/Name' or 'pkg/srv/Name'; raise ConversionError if unknown."""
    pkg, kind, name = split_type(type_name)
    try:
        module = importlib.import_module(f'{pkg}.{kind}')
    except ImportError:
        raise ConversionError(f"unknown interface package '{pkg}' (no Python module {pkg}.{kind})") from None
    cls = getattr(module, name, None)
    if cls is None or not isinstance(cls, type):
        raise ConversionError(f"unknown interface '{pkg}/{kind}/{name}'")
    return cls


def type_name_of(cls_or_msg: Any) -> str:
    """Return 'pkg/msg/Name' (or srv) of a generated class or instance."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    parts = cls.__module__.split('.')
    return f'{parts[0]}/{parts[1]}/{cls.__name__}'


def is_message(value: Any) -> bool:
    """Return True if value is a generated message instance or class."""
    return hasattr(value, 'get_fields_and_field_types') and hasattr(value, 'SLOT_TYPES')


def _namespaced_class(slot: Any) -> Any:
    return getattr(importlib.import_module('.'.join(slot.namespaces)), slot.name)


def _scalar_to_py(value: Any) -> Any:
    if isinstance(value, bytes):
        return value[0] if len(value) == 1 else list(value)
    if hasattr(value, 'item') and not isinstance(value, (list, tuple)):
        return value.item()  # numpy scalar
    return value


def msg_to_dict(msg: Any) -> Dict[str, Any]:
    """Return msg as a plain dict (nested dicts and lists of Python scalars), in field order."""
    return {name: _value_to_py(getattr(msg, name)) for name in msg.get_fields_and_field_types()}


def _value_to_py(value: Any) -> Any:
    if is_message(value):
        return msg_to_dict(value)
    if isinstance(value, (list, tuple, array.array)) or type(value).__name__ == 'ndarray':
        return [_value_to_py(v) for v in value]
    return _scalar_to_py(value)


def _convert_scalar(slot: Any, value: Any, path: str) -> Any:
    if isinstance(slot, (rdef.AbstractString, rdef.AbstractWString)):
        if not isinstance(value, str):
            if isinstance(value, (dict, list)):
                raise ConversionError(f"field '{path}' expects a string, got {type(value).__name__}")
            value = str(value)
        return value
    if isinstance(slot, rdef.BasicType):
        t = slot.typename
        if t == 'boolean':
            if not isinstance(value, bool):
                raise ConversionError(f"field '{path}' expects true/false, got {value!r}")
            return value
        if t in ('octet', 'byte'):
            if isinstance(value, bytes) and len(value) == 1:
                return value
            if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255:
                return bytes([value])
            raise ConversionError(f"field '{path}' expects a byte (0..255), got {value!r}")
        if t in _INT_RANGES:
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConversionError(f"field '{path}' expects an integer ({t}), got {value!r}")
            low, high = _INT_RANGES[t]
            if not low <= value <= high:
                raise ConversionError(f"field '{path}' is out of range for {t} ({low}..{high}): {value}")
            return value
        if t in _FLOAT_TYPES:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConversionError(f"field '{path}' expects a number ({t}), got {value!r}")
            return float(value)
    raise ConversionError(f"field '{path}': unsupported type {slot!r}")


def _convert(slot: Any, value: Any, path: str) -> Any:
    if isinstance(slot, rdef.NamespacedType):
        return fill_message(_namespaced_class(slot)(), value, path)
    if isinstance(slot, rdef.AbstractNestedType):
        if isinstance(value, (str, bytes)) and isinstance(slot.value_type, rdef.BasicType) \
                and slot.value_type.typename in ('octet', 'uint8', 'byte'):
            value = list(value.encode() if isinstance(value, str) else value)
        if not isinstance(value, (list, tuple)):
            raise ConversionError(f"field '{path}' expects a list, got {type(value).__name__}")
        if isinstance(slot, rdef.Array) and len(value) != slot.size:
            raise ConversionError(f"field '{path}' expects exactly {slot.size} values, got {len(value)}")
        if isinstance(slot, rdef.BoundedSequence) and len(value) > slot.maximum_size:
            raise ConversionError(f"field '{path}' accepts at most {slot.maximum_size} values, got {len(value)}")
        return [_convert(slot.value_type, v, f'{path}[{i}]') for i, v in enumerate(value)]
    return _convert_scalar(slot, value, path)


def fill_message(msg: Any, data: Any, path: str = '') -> Any:
    """Set the fields of msg from the dict data (missing fields keep their defaults) and return msg."""
    if data is None:
        return msg
    fields = list(msg.get_fields_and_field_types())
    label = path or type_name_of(msg)
    if not isinstance(data, dict):
        raise ConversionError(f"'{label}' expects a mapping of fields ({', '.join(fields) or 'no fields'}), "
                              f'got {type(data).__name__}: {data!r}')
    slots = dict(zip(fields, msg.SLOT_TYPES))
    for key, value in data.items():
        if key not in slots:
            raise ConversionError(f"unknown field '{key}' in {type_name_of(msg)} "
                                  f"(fields: {', '.join(fields) or 'none'})")
        sub = f'{path}.{key}' if path else str(key)
        converted = _convert(slots[key], value, sub)
        try:
            setattr(msg, key, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConversionError(f"field '{sub}': {detail}") from None
    return msg


def dict_to_msg(cls: Any, data: Any) -> Any:
    """Return a new instance of the message class cls filled from data."""
    return fill_message(cls(), data)


def parse_yaml(text: Optional[str]) -> Any:
    """Parse YAML text (a flow mapping like ros2's '{data: true}' or a block); '' -> {}."""
    if text is None or not text.strip():
        return {}
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        where = f' at line {mark.line + 1} column {mark.column + 1}' if mark is not None else ''
        raise ConversionError(f'malformed YAML{where}: {problem}: {text!r}') from None


def yaml_to_msg(cls: Any, text: Optional[str]) -> Any:
    """Return a new instance of cls filled from YAML text."""
    return dict_to_msg(cls, parse_yaml(text))


def msg_to_yaml(msg: Any) -> str:
    """Return msg as block YAML in the layout ros2 topic echo uses (field order kept)."""
    return yaml.safe_dump(msg_to_dict(msg), default_flow_style=False, sort_keys=False, allow_unicode=True)
