"""filterpy imported without scipy (scipy.stats, scipy.ndimage, scipy.linalg), and still
whole when asked.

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


def test_the_ukf_needs_no_scipy_and_each_filter_imports_what_it_uses_with_it():
    # a self-contained FMU carries what its instance imported before it saw a ping (the
    # trace, fmus/runtime/trace.py): a filter must import nothing new when it runs
    got = _fresh("""
        import json, sys

        def run(e):
            for k in range(30):
                e.observe(k + 1, True, 20.0 + 0.01 * k, 0.3, 0.1 * k, 0.0, 0.0)
                e.predict(0.1 if k % 3 else 0.2)  # process noise of two dt

        import components.estimator
        out = {"ukf_import": sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')}
        before = set(sys.modules)
        run(components.estimator.TargetEstimator())
        out["ukf_run"] = sorted(set(sys.modules) - before)
        import components.ekf
        out["ekf_import"] = "scipy.linalg" in sys.modules
        before = set(sys.modules)
        run(components.ekf.EkfTargetEstimator())
        out["ekf_run"] = sorted(set(sys.modules) - before)
        print(json.dumps(out))
    """)
    assert got == {"ukf_import": [], "ukf_run": [], "ekf_import": True, "ekf_run": []}


def test_outside_filterpys_import_scipy_is_the_real_one():
    got = _fresh("""
        import json, sys
        import numpy as np
        import components.estimator
        from filterpy.kalman import EKF, UKF
        from components.filterpy_deferred import DEFERRED_SCIPY, DEFERRED_SUBPACKAGES
        left = [n for n in DEFERRED_SCIPY + DEFERRED_SUBPACKAGES if n in sys.modules]
        import scipy, scipy.linalg
        a = np.array([[4.0, 1.0], [1.0, 3.0]])
        print(json.dumps({
            "left_in_sys_modules": left,
            "scipy_real": type(scipy).__name__ == "module" and hasattr(scipy, "__version__"),
            "linalg_real": scipy.linalg is sys.modules["scipy.linalg"]
                           and type(scipy.linalg).__name__ == "module",
            # filterpy's own names resolve to scipy's functions
            "ekf_inv": EKF.linalg.inv(a).tolist() == scipy.linalg.inv(a).tolist()
                       and EKF.linalg.inv is scipy.linalg.inv,
            "ukf_cholesky": UKF.cholesky(a).tolist() == scipy.linalg.cholesky(a).tolist(),
        }))
    """)
    assert got == {"left_in_sys_modules": [], "scipy_real": True, "linalg_real": True,
                   "ekf_inv": True, "ukf_cholesky": True}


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


def test_a_host_that_imported_scipy_first_keeps_it():
    got = _fresh("""
        import json, sys
        import scipy.linalg
        before = sys.modules["scipy.linalg"]
        import components.estimator
        from filterpy.kalman import EKF, UKF
        print(json.dumps({"same": sys.modules["scipy.linalg"] is before,
                          "ekf_linalg": EKF.linalg is before,
                          "ukf_cholesky": UKF.cholesky is scipy.linalg.cholesky}))
    """)
    assert got == {"same": True, "ekf_linalg": True, "ukf_cholesky": True}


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
