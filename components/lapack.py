"""Cholesky factors and inverses of real matrices (the entries' units are the caller's:
a factor has their square root's, an inverse their reciprocal's) at the price of numpy's
LAPACK call alone.

``numpy.linalg.cholesky(a)`` and ``numpy.linalg.inv(a)`` of a float64 array are
``numpy.linalg._umath_linalg.cholesky_lo(a, signature="d->d")`` (LAPACK ``dpotrf``, lower
triangle) and ``_umath_linalg.inv(a, signature="d->d")`` (``dgesv(a, I)``) behind ~22
Python calls of argument checks and an ``np.errstate`` block (numpy/linalg/_linalg.py;
5.0 against 2.0 us per call here for a 4 x 4 factor).  ``cholesky_lower`` and ``inv`` call
those gufuncs themselves, so the bits are numpy's by construction:

* a 2-D, non-empty float64 ``ndarray`` (either layout) goes to the gufunc, with numpy's
  floating-point error state set to ``ignore`` for the call (the context variable that
  ``np.errstate`` sets since numpy 2.0, set and reset: no warning is printed or raised
  from the gufunc, as none is from the public function);
* the gufunc marks a failure (a matrix that is not positive definite, a singular one) by
  a result of NaNs; a NaN in the result's first entry, an exception of the gufunc (e.g.
  not square) and any other input (another dtype or byte order, a subclass, a stack of
  matrices, an empty matrix, a list) go to the public function, which raises numpy's
  ``LinAlgError`` ("Matrix is not positive definite", "Singular matrix") or returns the
  same result (e.g. the NaN inverse of a matrix with a NaN).

The gufuncs and the error state's context variable are numpy's private names: they are
looked up once at import and checked there against the public functions on fixed matrices
(the same bytes and layout; a failure NaN and quiet even where the caller's error state
raises); if any is missing or behaves differently, ``cholesky_lower`` and ``inv`` are the
public functions themselves (``FAST`` is then False).
"""

import warnings

import numpy as np

_public_cholesky = np.linalg.cholesky
_public_inv = np.linalg.inv
_NDARRAY = np.ndarray
_FLOAT64 = np.dtype(np.float64)


def _private_parts():
    """(cholesky_lo, inv, errstate variable, its value for 'ignore everything'), or None."""
    try:
        from numpy._core._ufunc_config import _extobj_contextvar as state  # noqa: PLC0415
        from numpy.linalg import _umath_linalg  # noqa: PLC0415
        chol, inverse = _umath_linalg.cholesky_lo, _umath_linalg.inv
    except (ImportError, AttributeError):
        return None
    with np.errstate(all="ignore"):
        quiet = state.get()
    return chol, inverse, state, quiet


def _fast(gufunc, public, state, quiet):
    """``public(a)``, by ``gufunc(a, signature="d->d")`` where that is the same (see the
    module docstring)."""
    set_state, reset_state = state.set, state.reset

    def call(a):
        if type(a) is not _NDARRAY or a.dtype is not _FLOAT64 or a.ndim != 2 or not a.size:
            return public(a)
        token = set_state(quiet)
        try:
            result = gufunc(a, signature="d->d")
        except Exception:  # noqa: BLE001 - the public function raises its own error
            result = None
        finally:
            reset_state(token)
        if result is None:
            return public(a)
        first = result.item(0)
        if first != first:  # NaN: failed (or a NaN in a)
            return public(a)
        return result

    call.__name__ = call.__qualname__ = public.__name__
    call.__doc__ = f"``numpy.linalg.{public.__name__}(a)``, bit for bit (components.lapack)."
    return call


def _agrees(chol_lo, inverse, state, quiet):
    """True when the gufuncs give the public functions' bytes and layout on fixed
    matrices, and fail with NaN, no warning and no error in the ``quiet`` state even where
    the caller's error state would raise."""
    spd = np.array(((4.0, 1.2, -0.7), (1.2, 3.0, 0.4), (-0.7, 0.4, 2.5)))
    general = np.array(((0.3, -1.7), (2.9, 0.05)))
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        token = state.set(quiet)
        try:
            got = (chol_lo(spd, signature="d->d"), inverse(general, signature="d->d"),
                   inverse(spd, signature="d->d"))
            failed = (chol_lo(-spd, signature="d->d"), inverse(np.ones((2, 2)), signature="d->d"))
        finally:
            state.reset(token)
    want = (_public_cholesky(spd), _public_inv(general), _public_inv(spd))
    return (all(type(g) is _NDARRAY and g.dtype is _FLOAT64 and g.tobytes() == w.tobytes()
                and g.strides == w.strides for g, w in zip(got, want))
            and all(np.isnan(f).all() for f in failed))


def _build():
    """(cholesky_lower, inv, FAST): the gufuncs' wrappers if they pass ``_agrees``, else the
    public functions."""
    parts = _private_parts()
    try:
        if parts is not None and _agrees(*parts):
            chol_lo, inverse, state, quiet = parts
            return (_fast(chol_lo, _public_cholesky, state, quiet),
                    _fast(inverse, _public_inv, state, quiet), True)
    except Exception:  # noqa: BLE001 - anything unexpected: the public functions
        pass
    return _public_cholesky, _public_inv, False


cholesky_lower, inv, FAST = _build()
