"""filterpy's filters, imported without the scipy modules our filters never call.

``import filterpy.kalman`` runs ``filterpy/__init__.py``, which imports every subpackage:
``filterpy.stats`` imports ``scipy.stats`` (and ``scipy.sparse``), ``filterpy.discrete_bayes``
imports ``scipy.ndimage``. The Kalman filters take one name from them, ``logpdf``, and call
it only when a caller reads ``log_likelihood`` / ``likelihood``, which our estimators never
do. Measured on this machine: ``import filterpy.kalman`` 1.1 s, of which 0.7 s is those
two subpackages; the self-contained Estimator FMU carried 31 MB of scipy for them.

The rest of filterpy imports ``scipy.linalg`` at the top of its modules (0.26 s more, with
the parts of numpy scipy pulls in): ``from scipy.linalg import cholesky`` (``UKF``,
``sigma_points``, ``CubatureKalmanFilter``, ``square_root`` with ``qr`` and ``pinv``),
``inv`` (``fixed_lag_smoother``), ``expm`` and ``block_diag`` (``common``), and
``import scipy.linalg as linalg`` (``EKF``, ``fading_memory``, ``hinfinity``). The UKF path
of ``components.estimator`` calls none of them (its sigma points, inverse and process
noise are its own, with numpy); filterpy's EKF calls ``linalg.inv`` in its update.

While filterpy is first imported here, those modules are stand-in modules: a name taken
from one of them during that import is a deferred reference that imports the real module
at its first call or attribute access, and a stand-in module held by a filterpy module
(``linalg``) imports the real one at its first attribute access. So the UKF estimator
never imports scipy (``components.ekf`` imports the ``scipy.linalg`` its update needs). The
stand-ins are in ``sys.modules`` only during that import: outside it (another thread
during it, any later ``import scipy`` or ``import filterpy.stats`` anywhere) the real module
is imported and used, so filterpy and scipy behave as they always do, only later. Where
filterpy was already imported (a host that uses it), nothing is deferred; where scipy was,
it is not deferred.
"""

import importlib
import sys
import threading
import types

# filterpy's subpackages that the Kalman filters import but do not call on their path
DEFERRED_SUBPACKAGES = ("filterpy.stats", "filterpy.discrete_bayes")
# what filterpy's modules import of scipy (deferred unless scipy was imported before)
DEFERRED_SCIPY = ("scipy", "scipy.linalg")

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
    """A module not imported yet: deferred names during our import of filterpy, the real
    module (imported now, in its place in ``sys.modules``) otherwise."""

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


def _placed() -> list[str]:
    """The modules to stand in: those above not imported yet (scipy's only if no part of
    scipy is)."""
    names = [name for name in DEFERRED_SUBPACKAGES if name not in sys.modules]
    if "scipy" not in sys.modules:
        names += DEFERRED_SCIPY
    return names


def _import_filterpy_deferred():
    """Import filterpy.kalman and filterpy.common, the modules above standing in."""
    if "filterpy" in sys.modules:
        return
    placed = _placed()
    _importing.active = True
    try:
        for name in placed:
            sys.modules[name] = _StandIn(name)
        for name in placed:  # `import scipy.linalg as linalg` takes it from its parent
            parent, _, child = name.rpartition(".")
            if parent in placed:
                setattr(sys.modules[parent], child, sys.modules[name])
        importlib.import_module("filterpy.kalman")
        importlib.import_module("filterpy.common")
    finally:
        _importing.active = False
        for name in placed:
            if isinstance(sys.modules.get(name), _StandIn):
                del sys.modules[name]


_import_filterpy_deferred()

from filterpy.common import Q_continuous_white_noise  # noqa: E402
from filterpy.kalman import (ExtendedKalmanFilter, MerweScaledSigmaPoints,  # noqa: E402
                             UnscentedKalmanFilter)

__all__ = ["ExtendedKalmanFilter", "MerweScaledSigmaPoints", "Q_continuous_white_noise",
           "UnscentedKalmanFilter", "DEFERRED_SCIPY", "DEFERRED_SUBPACKAGES"]
