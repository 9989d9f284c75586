"""Shared pieces of the text formats: fast row formatting, metadata as JSON."""

from __future__ import annotations

import json
from typing import Sequence, TextIO

import numpy as np

from ..errors import FormatError
from ..progress import report

__all__ = ["FormatError", "ends_with_newline", "write_rows", "metadata_to_json",
           "metadata_from_json", "FLOAT"]

#: Enough digits for every float64 to read back bit for bit.
FLOAT = "%.17g"
_ROWS_PER_CHUNK = 100_000


def write_rows(handle: TextIO, columns: np.ndarray | Sequence[np.ndarray], row: str, *,
               labels: str | np.ndarray | None = None) -> None:
    """Write the rows of ``columns`` with one ``%``-format per block of rows.

    Parameters
    ----------
    columns : (n, k) array, or a sequence of (n,) and (n, w) arrays
        The values; a sequence is put together one block at a time (as
        float64), so that no (n, k) table of the whole set is ever made.
    row : str
        The ``%``-format of one row's values.
    labels : str or (n,) array of str, optional
        Text written before each row's values, and a space: one text for
        every row, or one per row (the species of an extxyz file).

    The loop runs over blocks of 100 000 rows, not over particles; progress
    is reported from the start (0 rows) and after every block.
    """
    parts = [columns] if isinstance(columns, np.ndarray) else list(columns)
    n = len(parts[0]) if parts else 0
    if isinstance(labels, str):
        row, labels = labels.replace("%", "%%") + " " + row, None
    elif labels is not None:
        row = "%s " + row
    report("writing", 0, n)
    for start in range(0, n, _ROWS_PER_CHUNK):
        stop = min(start + _ROWS_PER_CHUNK, n)
        block = np.column_stack([np.asarray(part[start:stop], dtype=np.float64)
                                 for part in parts])
        if labels is not None:
            labelled = np.empty((stop - start, block.shape[1] + 1), dtype=object)
            labelled[:, 0] = labels[start:stop]
            labelled[:, 1:] = block
            values = labelled.ravel().tolist()
        else:
            values = block.ravel().tolist()
        handle.write((row * (stop - start)) % tuple(values))
        report("writing", stop, n)


def ends_with_newline(path) -> bool:
    """True when the file's last byte is a newline (as every text file ase_sph writes).

    A file cut inside its last line can still parse, one number shorter;
    the missing newline is what gives it away.
    """
    with open(path, "rb") as handle:
        handle.seek(0, 2)
        if handle.tell() == 0:
            return False
        handle.seek(-1, 2)
        return handle.read(1) == b"\n"


def metadata_to_json(metadata: dict) -> str:
    """One line of ASCII JSON; arrays become lists.

    ``json.dumps`` escapes newlines and every non-ASCII character, so any
    string travels in an ASCII file on one line.
    """
    plain = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in metadata.items()}
    return json.dumps(plain, separators=(",", ":"))


def metadata_from_json(text: str, path: str) -> dict:
    """Parse metadata written by :func:`metadata_to_json`.

    Raises
    ------
    FormatError
        If ``text`` is not JSON of an object; names ``path``.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"{path!r}: its metadata line is not valid JSON ({exc.msg})") from None
    if not isinstance(data, dict):
        raise FormatError(f"{path!r}: its metadata line is not a JSON object")
    return data
