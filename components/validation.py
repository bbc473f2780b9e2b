"""Parameter checks shared by every component constructor.

Each check returns the value as a plain Python ``float`` (or ``int``) and
raises ``ValueError`` naming the parameter and the offending value, e.g.
``"m11 must be > 0 (got -1.0)"``.  NaN and infinities are always rejected.
"""

import math
import numbers


def real(name, value):
    """Return ``value`` as a finite float, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number (got {value!r})")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite (got {value!r})")
    return value


def positive(name, value):
    """Return ``value`` as a finite float > 0, else raise ``ValueError``."""
    value = real(name, value)
    if not value > 0.0:
        raise ValueError(f"{name} must be > 0 (got {value!r})")
    return value


def non_negative(name, value):
    """Return ``value`` as a finite float >= 0, else raise ``ValueError``."""
    value = real(name, value)
    if not value >= 0.0:
        raise ValueError(f"{name} must be >= 0 (got {value!r})")
    return value


def greater_than(name, value, bound, bound_name):
    """Return ``value`` as a finite float > ``bound``, else raise ``ValueError``."""
    value = real(name, value)
    if not value > bound:
        raise ValueError(
            f"{name} must be > {bound_name} = {bound!r} (got {value!r})")
    return value


def non_negative_int(name, value):
    """Return ``value`` as an int >= 0, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer (got {value!r})")
    value = int(value)
    if value < 0:
        raise ValueError(f"{name} must be >= 0 (got {value!r})")
    return value


def time_step(name, value):
    """Return a step size as a finite float > 0 (cheap check for hot paths)."""
    if not 0.0 < value < math.inf:
        raise ValueError(f"{name} must be > 0 and finite (got {value!r})")
    return value
