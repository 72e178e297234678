"""Whether a JSON value is what a TypedDict says: its keys (required and optional) and every value's type."""

from typing import Any, get_args, get_origin, get_type_hints, is_typeddict, Literal, Union


def conform(value: Any, typ: Any, where: str = '$') -> None:
    """Raise AssertionError naming the first place where ``value`` is not of ``typ`` (JSON: a tuple may be a list)."""
    origin, args = get_origin(typ), get_args(typ)
    if typ is Any:
        return
    if is_typeddict(typ):
        assert isinstance(value, dict), f'{where}: expected an object, got {type(value).__name__}'
        hints = get_type_hints(typ)
        missing = sorted(typ.__required_keys__ - set(value))
        unknown = sorted(set(value) - set(hints))
        assert not missing and not unknown, f'{where}: missing {missing}, unknown {unknown} ({typ.__name__})'
        for k, v in value.items():
            conform(v, hints[k], f'{where}.{k}')
    elif origin is Union:
        errors = []
        for alt in args:
            try:
                return conform(value, alt, where)
            except AssertionError as e:
                errors.append(str(e))
        raise AssertionError(' / '.join(errors))
    elif origin is Literal:
        assert value in args, f'{where}: {value!r} not one of {args}'
    elif origin in (list, tuple):
        assert isinstance(value, (list, tuple)), f'{where}: expected an array, got {type(value).__name__}'
        fixed = origin is tuple and not (len(args) == 2 and args[1] is Ellipsis)
        if fixed:
            assert len(value) == len(args), f'{where}: expected {len(args)} values, got {len(value)}'
        for i, v in enumerate(value):
            conform(v, args[i] if fixed else args[0], f'{where}[{i}]')
    elif origin is dict:
        assert isinstance(value, dict), f'{where}: expected an object, got {type(value).__name__}'
        for k, v in value.items():
            conform(k, args[0], f'{where} key {k!r}')
            conform(v, args[1], f'{where}.{k}')
    elif typ is float:
        assert isinstance(value, (int, float)) and not isinstance(value, bool), f'{where}: {value!r} is no number'
    elif typ is int:
        assert isinstance(value, int) and not isinstance(value, bool), f'{where}: {value!r} is no integer'
    elif typ is type(None):
        assert value is None, f'{where}: {value!r} is not null'
    else:
        assert isinstance(value, typ), f'{where}: {value!r} is no {typ.__name__}'
