"""The exception hierarchy of ase_sph.

Every error caused by bad input is a :class:`ValueError` subclass, so that
callers that already catch ``ValueError`` keep working, and the command line
can turn any of them into a one-line message.
"""

from __future__ import annotations

import math
import re
from numbers import Integral, Real

__all__ = [
    "AseSphError",
    "CaseError",
    "ColumnError",
    "DomainError",
    "EmptyDomainError",
    "FileExistsInputError",
    "FormatError",
    "InputError",
    "LammpsExportError",
    "MemoryLimitError",
    "NetError",
    "ShellError",
    "SymmetryError",
]


class AseSphError(ValueError):
    """Base class of every error ase_sph raises for bad input."""


class InputError(AseSphError):
    """A parameter has a value that cannot describe anything physical."""


class NetError(AseSphError):
    """An ``ase.Atoms`` object cannot serve as a periodic net."""


class ShellError(AseSphError):
    """A neighbour-shell table cannot answer the question asked of it."""


class SymmetryError(AseSphError):
    """spglib failed, or a net does not have the expected space group."""


class DomainError(InputError):
    """An object cannot serve as a domain, or a domain's description is bad."""


class EmptyDomainError(InputError):
    """The domain holds no lattice point of the net."""


class MemoryLimitError(InputError):
    """The request would make more particles (or a larger table) than allowed."""


class ColumnError(InputError):
    """A particle column has the wrong name, shape, dtype or values."""


class CaseError(InputError):
    """A case file is unreadable or holds a bad key."""


class FormatError(InputError):
    """A file is malformed, truncated or not an ase_sph particle set."""


class FileExistsInputError(InputError, FileExistsError):
    """The target exists and overwriting was not allowed."""


class LammpsExportError(InputError):
    """The set holds something a LAMMPS SPH data file cannot express."""


def validate_positive(name: str, value: object) -> float:
    """Return ``value`` as a float if it is a positive finite number.

    Parameters
    ----------
    name : str
        The parameter's name, quoted in the error message.
    value : object
        The value to check.

    Raises
    ------
    InputError
        If ``value`` is not a real number, or is zero, negative, NaN or
        infinite.
    """
    # bool is a Real; a spacing of True is a slip, not a length.
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(f"{name} must be a positive finite number, got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise InputError(f"{name} must be a positive finite number, got {value!r}")
    return number


def validate_finite(name: str, value: object) -> float:
    """Return ``value`` as a float if it is a finite real number (of either sign).

    Raises
    ------
    InputError
        If ``value`` is not a real number (a bool is not), or is NaN or infinite.
    """
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return float(value)


#: What a name that files carry must look like (a body's, a user column's):
#: an ASCII identifier, which every format of ase_sph can write as it is.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def validate_identifier(what: str, value: object) -> str:
    """Return ``value`` if it matches :data:`IDENTIFIER` (a letter, then letters, digits, _).

    Raises
    ------
    InputError
        For anything else, naming ``what`` (e.g. ``"a body name"``) and the value.
    """
    if not isinstance(value, str) or IDENTIFIER.fullmatch(value) is None:
        raise InputError(f"{what} must be a letter followed by letters, digits or _, "
                         f"got {value!r}")
    return value


#: Every ``tol`` of ase_sph is relative (to the spacing, or to a distance), and
#: below this: one bound for fill, shells, neighbour counts, point groups and walls.
TOL_BOUND = 0.01


def validate_tol(tol: object) -> float:
    """Return ``tol`` as a float if it is a relative tolerance: positive, finite, below 0.01.

    Raises
    ------
    InputError
        If ``tol`` is not a positive finite number below :data:`TOL_BOUND`.
    """
    value = validate_positive("tol", tol)
    if value >= TOL_BOUND:
        raise InputError(f"tol must be below {TOL_BOUND:g} (relative to the spacing), got {tol!r}")
    return value


def validate_positive_int(name: str, value: object) -> int:
    """Return ``value`` if it is an integer of at least 1.

    Raises
    ------
    InputError
        If ``value`` is not an integer or is smaller than 1.
    """
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise InputError(f"{name} must be a whole number of at least 1, got {value!r}")
    return int(value)


def validate_bool(name: str, value: object) -> bool:
    """Return ``value`` if it is True or False (numpy's bools too).

    Raises
    ------
    InputError
        For anything else: ``inclusive="no"`` is truthy, not False.
    """
    if isinstance(value, bool):
        return value
    import numpy  # only here: this module stays import-light for the CLI

    if not isinstance(value, numpy.bool_):
        raise InputError(f"{name} must be True or False, got {value!r}")
    return bool(value)
