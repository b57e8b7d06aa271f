"""Parameter checks with one error template.

Every check raises python-control's exception types, so callers that
catch the built-in ones keep working: ``ct.ControlArgument`` (a
``TypeError``) for a wrong kind of object, ``ct.ControlDimension`` (a
``ValueError``) for a wrong shape, ``ValueError`` for a bad value. The
message is "The '<name>' parameter of <owner> must be <expectation>. Got
<value> instead.", so a user sees which argument was wrong, what was
expected and what was given.
"""

from __future__ import annotations

import difflib
import numbers

import numpy as np
from control import ControlArgument, ControlDimension

__all__ = [
    "check_choice",
    "check_covariance",
    "check_diagonal",
    "check_finite_reference",
    "check_matrix",
    "check_nonnegative_real",
    "check_output_bound",
    "check_positive_int",
    "check_positive_real",
    "check_real",
    "check_unit_interval",
    "check_vector",
    "describe",
    "did_you_mean",
    "dimension_error",
    "parameter_error",
    "scaled_identity",
    "short_form",
]


def describe(value) -> str:
    """Short human-readable rendering of a parameter value."""
    if isinstance(value, np.ndarray):
        if value.ndim == 2 and value.shape[0] == value.shape[1]:
            off = value - np.diag(np.diag(value))
            if value.size and not np.any(off):
                d = np.diag(value)
                if d.size > 4:
                    return (
                        f"a diagonal {value.shape} matrix with diagonal in "
                        f"[{d.min():.6g}, {d.max():.6g}]"
                    )
                return f"diag({np.round(d, 6).tolist()})"
        if value.size > 8:
            return f"an array of shape {value.shape}"
        return f"array {np.round(value, 6).tolist()} of shape {value.shape}"
    return repr(value)


def short_form(value) -> str:
    """A matrix in a few characters: ``I``, ``0.01 I``, ``diag([1, 2])``, ``0``.

    Parameters
    ----------
    value : array_like or float or None

    Returns
    -------
    str
    """
    if value is None:
        return "none"
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:  # a diagonal, as the weights are kept
        arr = np.diag(arr)
    if arr.ndim == 2 and arr.shape[0] == arr.shape[1]:
        d = np.diag(arr)
        if not np.any(arr - np.diag(d)):
            if np.all(d == d[0]):
                c = float(d[0])
                return "0" if c == 0 else ("I" if c == 1 else f"{c:.4g} I")
            if d.size <= 4:
                return f"diag({[float(f'{x:.4g}') for x in d]})"
    if arr.ndim == 0:
        return f"{float(arr):.4g}"
    return describe(arr)


def parameter_error(
    name: str, owner: str, expectation: str, value, kind=ValueError
) -> Exception:
    """Build the error for a bad parameter (the caller raises it).

    ``kind=TypeError`` gives ``ct.ControlArgument``, a ``TypeError``.
    """
    if kind is TypeError:
        kind = ControlArgument
    return kind(
        f"The '{name}' parameter of {owner} must {expectation}. "
        f"Got {describe(value)} instead."
    )


def dimension_error(name: str, owner: str, expected, found) -> ControlDimension:
    """python-control's message for a wrong shape (the caller raises it).

    "Incompatible dimensions of the 'R' parameter of X; expected (2, 2) but
    found (3, 3)." as a ``ct.ControlDimension`` (a ``ValueError``).
    """
    return ControlDimension(
        f"Incompatible dimensions of the '{name}' parameter of {owner}; "
        f"expected {expected} but found {found}."
    )


def check_positive_int(value, name: str, owner: str, *, minimum: int = 1) -> int:
    """Return ``value`` as ``int`` if it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise parameter_error(
            name, owner, f"be an integer >= {minimum}", value, kind=TypeError
        )
    if value < minimum:
        raise parameter_error(name, owner, f"be an integer >= {minimum}", value)
    return int(value)


def check_flag(value, name: str, owner: str) -> bool:
    """Return ``value`` if it is True or False (a Python bool), else refuse it."""
    if not isinstance(value, bool):
        raise parameter_error(name, owner, "be True or False", value, TypeError)
    return value


def check_real(value, name: str, owner: str, expectation: str, accept) -> float:
    """Return ``value`` as ``float`` if it is a real number that ``accept`` takes.

    The one check of a real parameter; the others below are its instances.

    Parameters
    ----------
    value : object
        The parameter's value; ``bool`` is not taken for a number.
    name, owner : str
        Parameter and owner names used in the error message.
    expectation : str
        What the message says the value must be (``"be a real number in
        (0, 1]"``).
    accept : callable
        ``accept(value) -> bool`` for a real ``value``; NaN must fail it.

    Returns
    -------
    float

    Raises
    ------
    ct.ControlArgument
        If ``value`` is not a real number.
    ValueError
        If ``accept(value)`` is false.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise parameter_error(name, owner, expectation, value, kind=TypeError)
    if not accept(value):
        raise parameter_error(name, owner, expectation, value)
    return float(value)


def check_positive_real(
    value, name: str, owner: str, *, upper: float | None = None, inclusive=True
) -> float:
    """Return ``value`` as ``float`` if it is a finite real number > 0.

    Parameters
    ----------
    value : object
    name, owner : str
        Parameter and owner names used in the error message.
    upper : float, optional
        Also require ``value <= upper`` (``< upper`` if not ``inclusive``);
        a value above it is told "be a real number in (0, upper]".
    inclusive : bool
        Whether ``upper`` itself is allowed.

    Returns
    -------
    float
    """
    value = check_real(
        value, name, owner, "be a real number > 0", lambda v: np.isfinite(v) and v > 0
    )
    if upper is not None and not (value <= upper if inclusive else value < upper):
        interval = f"(0, {upper:g}{']' if inclusive else ')'}"
        raise parameter_error(name, owner, f"be a real number in {interval}", value)
    return value


def check_nonnegative_real(value, name: str, owner: str) -> float:
    """Return ``value`` as ``float`` if it is a finite real number >= 0.

    Parameters
    ----------
    value : object
    name, owner : str
        Parameter and owner names used in the error message.

    Returns
    -------
    float
    """
    return check_real(
        value, name, owner, "be a real number >= 0", lambda v: np.isfinite(v) and v >= 0
    )


def check_output_bound(value, name: str, owner: str) -> float | str | None:
    """Return an output bound setting: ``"auto"``, None, or a float > 0.

    Parameters
    ----------
    value : object
        ``"auto"`` (the bound derived from the reference), None (no bound)
        or a finite real number > 0.
    name, owner : str
        Parameter and owner names used in the error message.

    Returns
    -------
    float, "auto" or None
    """
    if value is None or (isinstance(value, str) and value == "auto"):
        return value
    return check_real(
        value,
        name,
        owner,
        "be 'auto', None or a real number > 0",
        lambda v: np.isfinite(v) and v > 0,
    )


def check_unit_interval(value, name: str, owner: str) -> float:
    """Return ``value`` as ``float`` if it is a real number in [0, 1).

    Parameters
    ----------
    value : object
    name, owner : str
        Parameter and owner names used in the error message.

    Returns
    -------
    float
    """
    return check_real(
        value, name, owner, "be a real number in [0, 1)", lambda v: 0.0 <= v < 1.0
    )


#: What a real scalar c that stands for c I must be, by the sign a matrix
#: check asks of the diagonal: (the message's expectation, the test).
_SCALAR_RULES = {
    "any": ("be a finite real number", np.isfinite),
    "positive": ("be a real number > 0", lambda v: np.isfinite(v) and v > 0),
    "nonnegative": ("be a real number >= 0", lambda v: np.isfinite(v) and v >= 0),
    "nonpositive": ("be a real number <= 0", lambda v: np.isfinite(v) and v <= 0),
}


def _real_scalar(value):
    """``value`` as a Python or numpy real number, or None if it is not one."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    return value


def scaled_identity(
    value, size: int, name: str, owner: str, *, sign: str = "any"
) -> np.ndarray | None:
    """``c * I`` of shape (size, size) if ``value`` is a real scalar c, else None.

    The one place where a scalar stands for a scaled identity: the matrix
    checks below call it, so every square matrix parameter of the package
    (Q1, Q2, Q3, R, Q_rho, P0, ...) takes ``c`` for ``c * np.eye(size)``.
    ``bool`` is not taken for a number; a 0-d real array is.

    Parameters
    ----------
    value : object
        The parameter's value.
    size : int
        Rows and columns of the identity.
    name, owner : str
        Parameter and owner names used in the error message.
    sign : {"any", "positive", "nonnegative", "nonpositive"}
        What c must be: finite, > 0, >= 0 or <= 0 (c I is then diagonal
        with that sign, positive definite or semidefinite).

    Returns
    -------
    ndarray, shape (size, size), or None
        None where ``value`` is not a real scalar (an array, a list, ...),
        for the caller's matrix check.

    Raises
    ------
    ValueError
        "The 'R' parameter of X must be a real number > 0. Got -1.0
        instead." for a scalar of the wrong sign, or not finite.

    Examples
    --------
    >>> scaled_identity(0.5, 2, "R", "X")
    array([[0.5, 0. ],
           [0. , 0.5]])
    >>> scaled_identity([[0.5]], 1, "R", "X") is None
    True
    """
    c = _real_scalar(value)
    if c is None:
        return None
    expectation, accept = _SCALAR_RULES[sign]
    c = check_real(c, name, owner, expectation, accept)
    return np.diag(np.full(size, c))  # +0 off the diagonal, whatever the sign


def check_vector(value, size: int, name: str, owner: str) -> np.ndarray:
    """Return ``value`` as a float64 array of shape (size,); a scalar if size is 1.

    The check of a sample (a measurement y_k, a reference, an input): a
    real scalar is taken for the one element when ``size == 1`` and only
    then, so a SISO loop may pass plain numbers. Entries are not checked
    for finiteness (NaN may mark a lost sample); the caller does that
    where it must.

    Parameters
    ----------
    value : array_like, shape (size,), or a real scalar when size == 1
    size : int
    name, owner : str
        Parameter and owner names used in the error message.

    Returns
    -------
    ndarray, shape (size,)

    Raises
    ------
    ct.ControlDimension
        "Incompatible dimensions of the 'y' parameter of ...; expected (2,)
        but found ()" for a scalar with size > 1 or any other shape.
    ct.ControlArgument
        If ``value`` is not numeric.
    """
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise parameter_error(
            name, owner, f"be a real array of shape {(size,)}", value, kind=TypeError
        ) from None
    if v.ndim == 0 and size == 1:
        v = v.reshape(1)
    if v.shape != (size,):
        raise dimension_error(name, owner, (size,), v.shape)
    return v


def check_matrix(
    value, shape: tuple[int, ...], name: str, owner: str, *, identity: bool = False
) -> np.ndarray:
    """Return ``value`` as a finite float64 array of exactly ``shape``.

    Parameters
    ----------
    value : array_like
    shape : tuple of int
    name, owner : str
        Parameter and owner names used in the error message.
    identity : bool
        Take a real scalar c for c I (:func:`scaled_identity`); ``shape``
        must then be square.

    Raises
    ------
    ValueError
        "Incompatible dimensions of the 'R' parameter of ...; expected (2, 2)
        but found (3, 3)" for a wrong shape, or a message for non-finite
        entries.
    """
    if identity:
        eye = scaled_identity(value, shape[0], name, owner)
        if eye is not None:
            return eye
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise parameter_error(
            name, owner, f"be a real array of shape {shape}", value, kind=TypeError
        ) from None
    if arr.shape != tuple(shape):
        raise dimension_error(name, owner, tuple(shape), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise parameter_error(name, owner, "have finite entries", arr)
    return arr


def check_diagonal(
    value, size: int, name: str, owner: str, *, sign: str = "positive"
) -> np.ndarray:
    """Return ``value`` as an ``(size, size)`` diagonal matrix.

    Parameters
    ----------
    value : array_like, shape (size, size), or float
        The matrix to check; a real scalar c stands for c I
        (:func:`scaled_identity`, which checks its sign).
    size : int
        Expected number of rows and columns.
    name, owner : str
        Parameter and owner names used in the error message.
    sign : {"positive", "nonnegative", "nonpositive", "any"}
        Required sign of the diagonal elements.
    """
    eye = scaled_identity(value, size, name, owner, sign=sign)
    if eye is not None:
        return eye
    arr = check_matrix(value, (size, size), name, owner)
    if np.any(arr - np.diag(np.diag(arr))):
        raise parameter_error(name, owner, "be a diagonal matrix", arr)
    diag = np.diag(arr)
    if sign == "positive" and np.any(diag <= 0):
        raise parameter_error(
            name, owner, "be diagonal with real positive elements", arr
        )
    if sign == "nonnegative" and np.any(diag < 0):
        raise parameter_error(name, owner, "be diagonal with elements >= 0", arr)
    if sign == "nonpositive" and np.any(diag > 0):
        raise parameter_error(name, owner, "be diagonal with elements <= 0", arr)
    return arr


def check_covariance(
    value, size: int, name: str, owner: str, *, definite: bool = True
) -> np.ndarray:
    """Return ``value`` as a symmetric positive (semi)definite (size, size) array.

    Parameters
    ----------
    value : array_like, shape (size, size), or float
        A real scalar c stands for c I (:func:`scaled_identity`): c > 0, or
        c >= 0 where semidefinite is enough.
    size : int
    name, owner : str
        Parameter and owner names used in the error message.
    definite : bool
        Require positive definite (else positive semidefinite).
    """
    sign = "positive" if definite else "nonnegative"
    eye = scaled_identity(value, size, name, owner, sign=sign)
    if eye is not None:
        return eye
    arr = check_matrix(value, (size, size), name, owner)
    scale = max(1.0, float(np.abs(arr).max()))
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * scale):
        raise parameter_error(name, owner, "be a symmetric matrix", arr)
    lam_min = float(np.linalg.eigvalsh(0.5 * (arr + arr.T)).min())
    if definite and lam_min <= 0:
        raise parameter_error(
            name, owner, "be positive definite (all eigenvalues > 0)", arr
        )
    if not definite and lam_min < -1e-12 * scale:
        raise parameter_error(
            name, owner, "be positive semidefinite (all eigenvalues >= 0)", arr
        )
    return arr


def did_you_mean(value, choices) -> str:
    """`` Did you mean 'UKF-Dual'?`` for a near miss of ``choices``, else ``""``.

    The same name in another case first, then the closest by
    :func:`difflib.get_close_matches` (ignoring case).

    Parameters
    ----------
    value : object
        What was given (only a str can be a near miss).
    choices : iterable of str
        The names that would have been accepted.

    Returns
    -------
    str
        Empty, or a sentence with a leading space, to append to a message.
    """
    if not isinstance(value, str):
        return ""
    folded = {}
    for choice in choices:
        folded.setdefault(choice.casefold(), choice)
    match = folded.get(value.casefold())
    if match is None:
        close = difflib.get_close_matches(value.casefold(), list(folded), n=1)
        match = folded[close[0]] if close else None
    return "" if match is None else f" Did you mean {match!r}?"


def check_choice(value, choices, name: str, owner: str, expectation=None):
    """Return ``value`` if it is one of ``choices``, else say which was meant.

    Parameters
    ----------
    value : object
    choices : sequence of str
    name, owner : str
        Parameter and owner names used in the error message.
    expectation : str, optional
        Default "be one of [...]".

    Returns
    -------
    object
        ``value``.

    Raises
    ------
    ValueError
        The template's message, then " Did you mean 'X'?" for a near miss
        (:func:`did_you_mean`).
    """
    choices = list(choices)
    if isinstance(value, str) and value in choices:
        return value
    expectation = f"be one of {choices}" if expectation is None else expectation
    error = parameter_error(name, owner, expectation, value)
    raise ValueError(f"{error}{did_you_mean(value, choices)}")


def check_finite_reference(y_d, name: str, owner: str) -> np.ndarray:
    """Return ``y_d`` (shape (s, T)) if every sample is finite, else say where not.

    A NaN or inf in the reference would first show up far from its cause
    (in a controller's law, or as an integrator's failure on a sampled
    plant), so it is refused before the loop starts.

    Parameters
    ----------
    y_d : ndarray, shape (s, T)
        The reference y_d,0 ... y_d,T-1.
    name, owner : str
        Parameter and owner names used in the error message.

    Returns
    -------
    ndarray, shape (s, T)

    Raises
    ------
    ValueError
        "The reference y_d of <owner> is not finite at k = <k>: ...".
    """
    bad = ~np.isfinite(y_d)
    if np.any(bad):
        k = int(np.argmax(bad.any(axis=0)))
        raise ValueError(
            f"The reference y_d of {owner} is not finite at k = {k}: "
            f"y_d[:, {k}] = {y_d[:, k].tolist()}; the '{name}' parameter must "
            "give finite values."
        )
    return y_d
