"""filterpy's filters, imported without the scipy modules our filters never call.

``import filterpy.kalman`` runs ``filterpy/__init__.py``, which imports every subpackage:
``filterpy.stats`` imports ``scipy.stats`` (and ``scipy.sparse``), ``filterpy.discrete_bayes``
imports ``scipy.ndimage``. The Kalman filters take one name from them, ``logpdf``, and call
it only when a caller reads ``log_likelihood`` / ``likelihood``, which our estimators never
do. Measured on this machine: ``import filterpy.kalman`` 1.1 s, of which 0.7 s is those
two subpackages; the self-contained Estimator FMU carried 31 MB of scipy for them.

While filterpy is first imported here, those two subpackages are stand-in modules: a name
taken from one of them during that import is a deferred reference that imports the real
subpackage at its first call or attribute access. Outside that import (another thread, or
any later ``import filterpy.stats`` / ``filterpy.stats.x``) the stand-in gives way to the
real subpackage, so filterpy behaves as it always does, only later. Where filterpy was
already imported (a host that uses it), nothing is deferred.
"""

import importlib
import sys
import threading
import types

# filterpy's subpackages that the Kalman filters import but do not call on their path
DEFERRED_SUBPACKAGES = ("filterpy.stats", "filterpy.discrete_bayes")

_importing = threading.local()


class _DeferredName:
    """``module.name``, imported at its first call or attribute access."""

    def __init__(self, module: str, name: str):
        self._where = (module, name)
        self._target = None

    def _resolve(self):
        if self._target is None:
            module, name = self._where
            self._target = getattr(importlib.import_module(module), name)
        return self._target

    def __call__(self, *args, **kwargs):
        return self._resolve()(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._resolve(), name)

    def __repr__(self):
        return "<deferred %s.%s>" % self._where


class _StandIn(types.ModuleType):
    """A subpackage not imported yet: deferred names during our import of filterpy,
    the real subpackage (imported now, in its place in ``sys.modules``) otherwise."""

    def __getattr__(self, name):
        if getattr(_importing, "active", False):
            if name.startswith("__"):  # the import system asking (__path__, __all__, ...)
                raise AttributeError(name)
            return _DeferredName(self.__name__, name)
        if sys.modules.get(self.__name__) is self:
            del sys.modules[self.__name__]
        real = importlib.import_module(self.__name__)
        self.__dict__.update(real.__dict__)  # whoever holds the stand-in sees the real names
        return getattr(real, name)


def _import_filterpy_deferred():
    """Import filterpy.kalman and filterpy.common, the subpackages above standing in."""
    if "filterpy" in sys.modules:
        return
    placed = [name for name in DEFERRED_SUBPACKAGES if name not in sys.modules]
    _importing.active = True
    try:
        for name in placed:
            sys.modules[name] = _StandIn(name)
        importlib.import_module("filterpy.kalman")
        importlib.import_module("filterpy.common")
    except BaseException:
        for name in placed:
            if isinstance(sys.modules.get(name), _StandIn):
                del sys.modules[name]
        raise
    finally:
        _importing.active = False


_import_filterpy_deferred()

from filterpy.common import Q_continuous_white_noise  # noqa: E402
from filterpy.kalman import (ExtendedKalmanFilter, MerweScaledSigmaPoints,  # noqa: E402
                             UnscentedKalmanFilter)

__all__ = ["ExtendedKalmanFilter", "MerweScaledSigmaPoints", "Q_continuous_white_noise",
           "UnscentedKalmanFilter", "DEFERRED_SUBPACKAGES"]
