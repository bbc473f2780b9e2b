"""filterpy imported without scipy.stats / scipy.ndimage, and still whole when asked.

Each check runs in a fresh interpreter: what matters is what an import loads first.
"""
import json
import subprocess
import sys
import textwrap


def _fresh(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, check=True, timeout=120)
    return json.loads(out.stdout.splitlines()[-1])


def test_the_estimators_import_neither_scipy_stats_nor_scipy_ndimage():
    seen = _fresh("""
        import json, sys
        import components.estimator, components.ekf
        print(json.dumps(sorted(m for m in sys.modules
                                if m.split('.')[:2] in (['scipy', 'stats'], ['scipy', 'ndimage']))))
    """)
    assert seen == []


def test_filterpy_stays_whole_for_later_users_of_its_subpackages():
    got = _fresh("""
        import json, sys
        import numpy as np
        import components.estimator
        import filterpy, filterpy.stats
        from filterpy.stats import *          # no __all__: every public name of stats.py
        from filterpy.discrete_bayes import normalize
        from filterpy.kalman import UnscentedKalmanFilter, MerweScaledSigmaPoints
        ukf = UnscentedKalmanFilter(2, 1, 1.0, lambda z: z[:1], lambda x, dt: x,
                                    MerweScaledSigmaPoints(2, 0.1, 2.0, 1.0))
        ukf.predict(); ukf.update(np.array([0.5]))
        from scipy.stats import multivariate_normal
        print(json.dumps({
            "star_import": "logpdf" in dir() and "norm_cdf" in dir(),
            "stats_real": type(sys.modules["filterpy.stats"]).__name__,
            "package_attr_is_module": filterpy.stats is sys.modules["filterpy.stats"],
            "normalize": normalize(np.array([1.0, 3.0])).tolist(),
            "log_likelihood": float(ukf.log_likelihood),
            "scipy_value": float(multivariate_normal.logpdf(ukf.y, cov=ukf.S)),
        }))
    """)
    assert got["star_import"] and got["package_attr_is_module"]
    assert got["stats_real"] == "module"
    assert got["normalize"] == [0.25, 0.75]
    assert got["log_likelihood"] == got["scipy_value"]


def test_a_host_that_imported_filterpy_first_keeps_its_modules():
    got = _fresh("""
        import json, sys
        import filterpy.stats
        before = sys.modules["filterpy.stats"]
        import components.estimator
        print(json.dumps({"same": sys.modules["filterpy.stats"] is before,
                          "scipy_stats": "scipy.stats" in sys.modules}))
    """)
    assert got == {"same": True, "scipy_stats": True}
