"""Controller name → class. Controllers register themselves when their module is imported;
``core/controllers/__init__.py`` imports every controller module, and Python runs it before
this module can be imported, so the table is complete whenever it is read."""

from __future__ import annotations

from core.params import ConfigError

_REGISTRY: dict = {}


def register(cls):
    """Class decorator: make ``cls`` available under ``cls.name``."""
    if cls.name in _REGISTRY:
        raise ValueError(f"controller name {cls.name!r} registered twice")
    _REGISTRY[cls.name] = cls
    return cls


def get(name):
    """The controller class registered as ``name``; ConfigError naming the field otherwise."""
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ConfigError("controller", f"unknown controller {name!r}; available: {', '.join(names())}")
    return _REGISTRY[name]


def names() -> list[str]:
    return list(_REGISTRY)


def describe_all() -> list[dict]:
    return [_REGISTRY[n].describe() for n in names()]
