"""Numbers for a chapter's prose: ``glue_num`` stores a value that the text quotes.

A chapter computes a number in a cell and glues it; its Markdown then writes
``{glue:text}`key:.2e``` (or, from another page, ``{glue:text}`../notebooks/pN.ipynb::key:fmt```),
so every number in the prose comes from an executed cell.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["glue_num"]


def glue_num(key: str, value) -> None:
    """Glue ``value`` under ``key`` as a plain float.

    A plain float, because a numpy 2 scalar's text is ``np.float64(...)`` and a
    format spec would not apply. A value that is not a finite real number is a
    ValueError: the prose would otherwise print "nan" or "inf" as a result.
    """
    if not isinstance(key, str) or not key:
        raise ValueError(f"glue_num: key must be a non-empty string, got {key!r}")
    if isinstance(value, bool):
        raise ValueError(f"glue_num({key!r}): value must be a real number, got {value!r}")
    if not isinstance(value, numbers.Real):
        try:
            value = float(value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"glue_num({key!r}): value must be a real number, got {value!r}") from exc
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"glue_num({key!r}): value must be finite, got {value}")
    from myst_nb import glue  # only chapters glue; armlib itself does not need myst_nb

    glue(key, value, display=False)
