"""CSV files that are safe to open in a spreadsheet (OWASP's "CSV injection").

A spreadsheet reads a cell that begins with ``=``, ``+``, ``-`` or ``@`` as a formula (some drop a
leading tab or carriage return and read what follows), and a formula can fetch a link carrying
the sheet's other cells or start a program. Participants write many exported texts
(panel ids, questionnaire answers, their browser's name and User-Agent), so every CSV made for a
person to open (the tidy export, ``perceptlab participants``, ``perceptlab codes``, the
dashboard's download) is written by :func:`to_csv`, which prefixes such a text cell with a
single quote ``'``: the spreadsheet shows the text, runs nothing, and the quote is the only
change. A number is no formula and stays as it is, a number or a text that is one
(``-1``, ``-0.5``).

Psych-DS's data files are read by programs, not opened as sheets: they, like JSON, are written
exact (``exact=True``).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable
from typing import Any

FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
# What a spreadsheet reads as a plain number: a text like this is no formula.
NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def neutralised(value: Any) -> Any:
    """`value` as a spreadsheet must get it: a text that would start a formula, quoted."""
    if isinstance(value, str) and value.startswith(FORMULA_START) and not NUMBER.fullmatch(value):
        return "'" + value
    return value


def _cell(value: Any, exact: bool) -> Any:
    if isinstance(value, bool):  # as JSON and the analysis write them
        return str(value).lower()
    return value if exact else neutralised(value)


def to_csv(
    columns: list[str],
    rows: Iterable[dict[str, Any]],
    *,
    delimiter: str = ",",
    exact: bool = False,
) -> str:
    """The rows under a header of `columns` (a missing value is an empty cell), every text
    cell :func:`neutralised` unless `exact`."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, delimiter=delimiter, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({name: _cell(value, exact) for name, value in row.items()})
    return buffer.getvalue()
