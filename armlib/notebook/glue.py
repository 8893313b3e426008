"""Numbers for a chapter's prose, each from an executed cell: ``glue_num`` stores one, which the Markdown
quotes as ``{glue:text}`key:.2e``` (from another page ``{glue:text}`../notebooks/pN.ipynb::key:fmt```).
"""

from .. import _checks

__all__ = ["glue_num"]


def glue_num(key: str, value) -> None:
    """Glue ``value`` under ``key`` as a plain float (a numpy scalar's text would be ``np.float64(...)``).

    Raises
    ------
    ValueError
        For an empty key, or a value that is not a finite real number (the prose would print "nan").
    """
    if not isinstance(key, str) or not key:
        raise ValueError(f"glue_num: key must be a non-empty string, got {key!r}")
    value = _checks.finite_scalar(f"glue_num({key!r}): value", value)
    from myst_nb import glue  # only chapters glue; armlib itself does not need myst_nb

    glue(key, value, display=False)
