"""HTML tables of the report, written directly (every cell escaped), and the natural order of
names in them (``drop_2`` before ``drop_10``)."""

from __future__ import annotations

import html
import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from restitution.tables import Table

#: longest text shown in a table cell (a cell of a results file may hold any text: an error
#: message, a simulation's message, a cell edited by hand)
MAX_CELL_CHARS = 300

#: units a header does not name: dimensionless numbers and counts (``"1"``), text and flags (``""``)
NO_UNIT = ("", "1")

_DIGITS = re.compile(r"(\d+)")


def natural_key(text: object) -> tuple:
    """Sort key of a name in natural order: runs of digits compare as numbers, the rest
    case-insensitively (``drop_2`` < ``drop_10``, ``h200um`` < ``h1000um``).

    Parameters
    ----------
    text : object
        A name (anything; it is sorted by its ``str``).

    Returns
    -------
    tuple
    """
    parts = _DIGITS.split(str(text))
    return tuple((0, int(p), "") if i % 2 else (1, 0, p.casefold()) for i, p in enumerate(parts) if p)


def format_number(value: float) -> str:
    """A float of a results table as shown: 4 significant digits, NaN empty."""
    if not np.isfinite(value):
        return "" if np.isnan(value) else str(value)
    return f"{value:.4g}"


def cell_text(value: object) -> str:
    """One table cell as HTML: floats to 4 significant digits, missing values empty, text cut
    after :data:`MAX_CELL_CHARS` characters (the page must not grow with the number of drops)."""
    if isinstance(value, float):
        return format_number(value)
    if value is None or value is pd.NA or value is pd.NaT:
        return ""
    text = str(value)
    if len(text) > MAX_CELL_CHARS:
        return (f"{html.escape(text[:MAX_CELL_CHARS])}&hellip; <span class=\"note\">"
                f"({len(text) - MAX_CELL_CHARS} more characters in the CSV file)</span>")
    return html.escape(text)


def header_html(name: str, schemas: Sequence[Table] = ()) -> str:
    """A column's header cell content: its name and, when the first of ``schemas`` that declares
    it gives one, its unit on a line of its own and what it means as the tooltip.

    Parameters
    ----------
    name : str
        The column name.
    schemas : sequence of Table
        Where the column may be declared (:mod:`restitution.tables`), searched in order.

    Returns
    -------
    str
        HTML (escaped): the bare name for a column none of them declares.
    """
    column = next((c for c in (schema.column(name) for schema in schemas) if c is not None), None)
    if column is None:
        return html.escape(name)
    unit = "" if column.unit in NO_UNIT else f"<br><span class=\"unit\">{html.escape(column.unit)}</span>"
    return f"<span title=\"{html.escape(column.doc)}\">{html.escape(name)}</span>{unit}"


def table_html(table: pd.DataFrame, *, text_columns: Sequence[str] = (), html_columns: Sequence[str] = (),
               css_class: str = "", schemas: Sequence[Table] = ()) -> str:
    """The table as HTML in a horizontally scrolling box.

    Written directly: pandas' ``to_html`` takes ~25 ms per 100 rows, which a gallery of
    10,000 drops pays 100 times.

    Parameters
    ----------
    table : pandas.DataFrame
        Shown as it is, its column names as headers (escaped).
    text_columns : sequence of str
        Columns aligned left (prose such as error messages and names); numbers align right.
    html_columns : sequence of str
        Columns whose cells are HTML already (escaped by the caller), inserted as they are.
    css_class : str
        Class of the ``<table>`` element.
    schemas : sequence of Table
        The results tables whose declarations head the columns (:func:`header_html`: unit and
        meaning); none: the bare names.

    Returns
    -------
    str
    """
    attrs = [' class="text"' if c in text_columns else "" for c in table.columns]
    head = "".join(f"<th{a}>{header_html(str(c), schemas)}</th>" for c, a in zip(table.columns, attrs))
    raw = [c in html_columns for c in table.columns]
    rows = "".join("<tr>" + "".join(f"<td{a}>{v if r else cell_text(v)}</td>" for v, a, r in zip(values, attrs, raw))
                   + "</tr>" for values in table.itertuples(index=False, name=None))
    klass = f' class="{css_class}"' if css_class else ""
    return f'<div class="scroll"><table{klass}><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table></div>'
