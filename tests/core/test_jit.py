"""Every kernel of core is compiled through core.jit: cached, and without numba's reference
counting (the atomic counts were a quarter of an agent's run; core/jit.py)."""

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import core


def _kernels():
    for info in pkgutil.walk_packages(core.__path__, "core."):
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                yield f"{info.name}.{name}", value


def test_every_kernel_is_cached_and_borrows_its_arrays():
    kernels = dict(_kernels())
    assert len(kernels) > 50
    for name, dispatcher in kernels.items():
        assert dispatcher.targetoptions.get("_nrt") is False, f"{name}: compiled with reference counting"
        assert dispatcher._cache.__class__.__name__ != "NullCache", f"{name}: not cached"
