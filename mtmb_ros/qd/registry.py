"""The algorithm registry: an algorithm is one class, its parameters a dataclass in it, and one line registers it.

An algorithm class (ask/tell on :class:`~mtmb_ros.qd.base.Algorithm`) sets ``name`` (the key of
``experiment.algorithm`` and of the ``algorithms`` section), ``title`` (its name in reports) and ``Params``, a
dataclass whose fields are its parameters, each declared with :func:`param` (its default, its check and what
is expected). ``@register`` (or ``register(cls)``) adds it to :data:`ALGORITHMS`. Everything else derives from
that: the validation of the ``algorithms`` section (:func:`check_params`, used by :mod:`mtmb_ros.config`), the
defaults ``config/default.yaml`` must write (:func:`defaults`, checked by ``test/test_config.py``) and the
display names of the reports (:func:`titles`).
"""

import contextlib
import copy
import dataclasses
from typing import Any, Callable, Dict, Iterator, Mapping, TypeVar

from mtmb_ros.params import show

# A class of :class:`mtmb_ros.qd.base.Algorithm` (which imports this module: it is not imported here).
AlgorithmClass = Any
#: Every registered algorithm: name -> class (the object :data:`mtmb_ros.qd.ALGORITHMS` is).
ALGORITHMS: Dict[str, AlgorithmClass] = {}
A = TypeVar('A')


def param(default: Any, check: Callable[[Any], bool], expected: str) -> Any:
    """Declare a field of an algorithm's ``Params``: its default, a check of a value, what the check expects."""
    return dataclasses.field(default_factory=lambda: copy.deepcopy(default),
                             metadata={'check': check, 'expected': expected})


def int_at_least(least: int) -> Callable[[Any], bool]:
    """Return the check of an integer parameter >= ``least`` (a bool is no integer)."""
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= least


def register(cls: A) -> A:
    """Add algorithm ``cls`` under ``cls.name`` (a decorator); ``ValueError`` if the name is taken."""
    c: Any = cls
    if c.name in ALGORITHMS and ALGORITHMS[c.name] is not cls:
        raise ValueError(f'algorithm {c.name!r} is registered twice ({ALGORITHMS[c.name].__name__}, '
                         f'{c.__name__})')
    if not dataclasses.is_dataclass(c.Params):
        raise ValueError(f'algorithm {c.name!r}: Params must be a dataclass')
    ALGORITHMS[c.name] = c
    return cls


@contextlib.contextmanager
def registered(cls: AlgorithmClass) -> Iterator[AlgorithmClass]:
    """Register ``cls`` for the duration of a ``with`` block (tests)."""
    register(cls)
    try:
        yield cls
    finally:
        ALGORITHMS.pop(cls.name, None)


def get(name: str) -> AlgorithmClass:
    """Return the class of algorithm ``name``; ``ValueError`` names the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f'unknown algorithm {name!r}; known: {", ".join(sorted(ALGORITHMS))}')
    return ALGORITHMS[name]


def fields_of(cls: AlgorithmClass) -> Dict[str, 'dataclasses.Field[Any]']:
    """Return the declared parameters of algorithm ``cls``: name -> dataclass field."""
    return {f.name: f for f in dataclasses.fields(cls.Params)}


def check_params(name: str, params: Mapping[Any, Any]) -> Dict[str, Any]:
    """Return ``params`` of algorithm ``name`` checked against its declaration; ``ValueError`` names the key."""
    declared = fields_of(ALGORITHMS[name])
    unknown = sorted(str(k) for k in set(params) - set(declared))
    if unknown:
        raise ValueError(f'algorithms.{name}: unknown parameters {unknown}; known: {sorted(declared)}')
    for key, value in params.items():
        meta = declared[key].metadata
        if not meta['check'](value):
            raise ValueError(f'algorithms.{name}.{key}: expected {meta["expected"]}, got {show(value)}')
    return dict(params)


def make_params(cls: AlgorithmClass, params: Mapping[str, Any]) -> Any:
    """Return ``cls.Params`` with ``params`` over the defaults (keys it does not declare are left out)."""
    declared = fields_of(cls)
    return cls.Params(**{k: v for k, v in params.items() if k in declared})


def defaults() -> Dict[str, Dict[str, Any]]:
    """Return every algorithm's default parameters (what ``config/default.yaml``'s ``algorithms`` says)."""
    return {name: dataclasses.asdict(cls.Params()) for name, cls in ALGORITHMS.items()}


def titles() -> Dict[str, str]:
    """Return every algorithm's display name: name -> title."""
    return {name: cls.title or name for name, cls in ALGORITHMS.items()}
