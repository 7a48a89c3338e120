"""Reporting: numbers, fixed-width text tables and JSON for people and scripts, in one place.

The command line (``jamkit ...``), ``jamkit theory-check`` and the pymunk cross-check print their
results through these functions, so a number reads the same in every table. Files a run keeps
(run.json, states.csv) are written by :mod:`jamkit.io` and :mod:`jamkit.runs`, which need exact,
round-trip formats instead.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["format_number", "format_table", "format_mapping", "json_safe", "json_text"]


def format_number(value, digits: int = 6, none: str = "-") -> str:
    """A table cell: floats with ``digits`` significant digits (``'nan'``, ``'inf'`` as such), integers
    and booleans as they are, ``None`` as ``none``, anything else by ``str``.

    >>> format_number(0.123456789), format_number(3), format_number(None), format_number(float("inf"))
    ('0.123457', '3', '-', 'inf')
    >>> format_number(1.5e-9, digits=3), format_number(True), format_number("fire")
    ('1.5e-09', 'True', 'fire')
    """
    if value is None:
        return none
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.{digits}g}"
    return str(value)


def format_compact(value, none: str = "-") -> str:
    """A short table cell for values spanning many decades: 4 significant digits in [1e-3, 1e4), else
    scientific with 3 (``0`` and ``nan`` as such); integers, booleans, ``None`` as :func:`format_number`.

    >>> format_compact(0.0123456), format_compact(2.5e-7), format_compact(0.0), format_compact(7)
    ('0.01235', '2.50e-07', '0', '7')
    """
    if isinstance(value, (float, np.floating)) and not isinstance(value, bool):
        v = float(value)
        if v == 0:
            return "0"
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if 1e-3 <= abs(v) < 1e4 else f"{v:.2e}"
    return format_number(value, none=none)


def format_table(rows: Sequence[Mapping], columns: Sequence[str], *, align: str = "right",
                 digits: int = 6, none: str = "-") -> str:
    """A fixed-width text table of ``rows`` (dicts) restricted to ``columns``: a header line, a line of
    dashes, one line per row; cells by :func:`format_number` (a row without a column shows ``none``),
    columns two spaces apart and as wide as their widest cell. ``align`` is ``'right'`` (numbers) or
    ``'left'`` (text; trailing blanks are stripped). No trailing newline.

    >>> print(format_table([{"n": 10, "p_star": 1.25e-3}, {"n": 200, "p_star": None}], ["n", "p_star"]))
      n   p_star
    ---  -------
     10  0.00125
    200        -
    """
    if align not in ("left", "right"):
        raise ValueError(f"align must be 'left' or 'right', got {align!r}.")
    cells = [[format_number(r.get(c), digits, none) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[k]) for row in cells]) for k, c in enumerate(columns)]

    def line(values) -> str:
        if align == "right":
            return "  ".join(v.rjust(w) for v, w in zip(values, widths))
        return "  ".join(v.ljust(w) for v, w in zip(values, widths)).rstrip()

    return "\n".join([line(columns), line(["-" * w for w in widths])] + [line(r) for r in cells])


def format_mapping(mapping: Mapping, digits: int = 6) -> str:
    """``key  value`` lines, keys left-aligned to the longest, values by :func:`format_number`.

    >>> print(format_mapping({"z": 4.0, "p_star": 0.001}))
    z       4
    p_star  0.001
    """
    width = max((len(str(k)) for k in mapping), default=0)
    return "\n".join(f"{str(k).ljust(width)}  {format_number(v, digits)}" for k, v in mapping.items())


def json_safe(obj):
    """``obj`` with every non-finite float replaced by None (JSON has no nan or inf), numpy scalars and
    arrays turned into Python numbers and lists, tuples into lists, recursively.

    >>> json_safe({"a": float("nan"), "b": (1, np.float64(2.5)), "c": np.array([0.5, np.inf])})
    {'a': None, 'b': [1, 2.5], 'c': [0.5, None]}
    """
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.bool_, np.integer, np.floating)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Mapping):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def json_text(obj) -> str:
    """``obj`` as indented JSON text (:func:`json_safe` first, so nan and inf print as null).

    >>> print(json_text({"p_star": float("nan"), "z": 4}))
    {
      "p_star": null,
      "z": 4
    }
    """
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)
