"""Values that cannot change: frozen dataclasses that say how to make a new one, and pickle anew."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["value", "readonly"]


def readonly(arr):
    """A read-only copy of the array ``arr`` (anything else as it is): no entry can change under a check."""
    if not isinstance(arr, np.ndarray):
        return arr
    arr = np.array(arr)
    arr.flags.writeable = False
    return arr


def _rebuild(cls, kwargs):
    return cls(**kwargs)


def value(cls):
    """``cls`` as a frozen dataclass: assigning to it raises, saying to build a new one with
    ``dataclasses.replace`` (which runs ``__post_init__``'s checks again); it pickles by its
    constructor's arguments, so derived data (generated code) is rebuilt on load, never pickled."""
    cls = dataclasses.dataclass(cls, frozen=True, eq=False)
    name = cls.__name__

    def __setattr__(self, attr, _=None):
        raise dataclasses.FrozenInstanceError(
            f"a {name} cannot change after it is built: make a new one, e.g. "
            f"dataclasses.replace(obj, {attr}=...), which checks the new value")

    def __reduce__(self):
        return _rebuild, (type(self), {f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    cls.__setattr__ = cls.__delattr__ = __setattr__
    cls.__reduce__ = __reduce__
    return cls
