"""pandas interop (optional: ``pip install rorag[study]``). pandas is
imported only when a DataFrame is asked for or given."""

from __future__ import annotations

import warnings
from typing import Any, Mapping, Optional, Tuple

import numpy as np
import numpy.typing as npt

from ._checks import input_error
from ._types import ColumnWarning

__all__ = ["WALK_COLUMNS", "import_pandas", "is_table", "knee_lookalike", "split_walk", "table_columns", "to_frame"]

#: The walk columns ``process``/``calibrate`` take from a table (the header
#: of a walk CSV); ``knee_deg`` is optional.
WALK_COLUMNS = ("t_s", "thigh_deg", "knee_deg")


def import_pandas() -> Any:
    """The pandas module, or an ImportError with the install hint."""
    try:
        import pandas
    except ImportError as e:
        raise ImportError("this needs pandas: pip install pandas  (or pip install rorag[study])") from e
    return pandas


def is_table(obj: Any) -> bool:
    """A DataFrame-like or a mapping of columns (a ``read_walk`` dict): has
    string column keys, not an array."""
    if isinstance(obj, Mapping):
        return True
    return hasattr(obj, "columns") and hasattr(obj, "__getitem__") and not isinstance(obj, np.ndarray)


def knee_lookalike(columns: Any) -> Optional[str]:
    """The warning for a table without ``knee_deg`` but with a column whose
    name says knee (``knee``, ``Knee angle`` ...), else None."""
    if "knee_deg" in columns:
        return None
    lookalike = [c for c in columns if isinstance(c, str) and "knee" in c.lower()]
    if not lookalike:
        return None
    return (f"the table has no knee_deg column but {', '.join(map(repr, lookalike))}: "
            "running thigh only (rename the column to knee_deg to use it)")


def table_columns(table: Any) -> list:  # type: ignore[type-arg]
    """The column names of a DataFrame or a mapping."""
    return list(table.keys()) if isinstance(table, Mapping) else list(table.columns)


def split_walk(
    table: Any, thigh: Any, knee: Any, warn: bool = True
) -> Tuple[npt.ArrayLike, npt.ArrayLike, Optional[npt.ArrayLike]]:
    """``(t, thigh, knee)`` of a table with the walk columns (``knee_deg``
    optional); ``thigh``/``knee`` must not be given as well. A column that
    looks like the knee but is not named ``knee_deg`` gives a
    :class:`rorag.ColumnWarning` (unless ``warn`` is False)."""
    if thigh is not None or knee is not None:
        raise TypeError("pass either a table with t_s, thigh_deg[, knee_deg] columns or arrays t, thigh[, knee]")
    columns = list(table.keys()) if isinstance(table, Mapping) else list(table.columns)
    missing = [c for c in WALK_COLUMNS[:2] if c not in columns]
    if missing:
        raise input_error(f"the table has no column {', '.join(map(repr, missing))} "
                          f"(expected t_s, thigh_deg[, knee_deg]; it has {columns})")
    message = knee_lookalike(columns)
    if message is not None and warn:
        warnings.warn(message, ColumnWarning, stacklevel=3)
    return table["t_s"], table["thigh_deg"], table["knee_deg"] if "knee_deg" in columns else None


def table_load(table: Any) -> Optional[npt.ArrayLike]:
    """The ``axial_load_n`` column of a walk table (N, the pylon's load
    cell), or None when it has none."""
    columns = list(table.keys()) if isinstance(table, Mapping) else list(table.columns)
    return table["axial_load_n"] if "axial_load_n" in columns else None


def to_frame(output: Mapping[str, npt.NDArray[Any]]) -> Any:
    """A ``pandas.DataFrame`` of a ``Generator.process`` output: the columns
    of ``rorag replay`` in its order, the arrays' dtypes kept (no copy of the
    data where pandas allows)."""
    pd = import_pandas()
    return pd.DataFrame(dict(output), copy=False)
