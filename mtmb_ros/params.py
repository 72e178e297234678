"""Building validated parameter dataclasses from plain mappings (the config file's sections)."""

from dataclasses import fields


def from_mapping(cls, mapping, section):
    """Build ``cls`` from ``mapping``, rejecting unknown keys, then call its ``validate()``.

    Numeric tuple fields (ranges, vectors) are converted from YAML lists to tuples of floats; a value of the
    wrong type becomes a ``ValueError`` naming ``section``.
    """
    d = dict(mapping or {})
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(d) - set(known))
    if unknown:
        raise ValueError(f'unknown {section} parameters: {unknown}')
    try:
        for name, f in known.items():
            if name in d and isinstance(f.default, tuple) and all(isinstance(v, (int, float)) for v in f.default):
                d[name] = tuple(float(v) for v in d[name])
        cfg = cls(**d)
    except (TypeError, ValueError) as e:
        raise ValueError(f'bad {section} parameter: {e}') from None
    cfg.validate()
    return cfg
