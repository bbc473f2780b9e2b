"""components.lapack: numpy.linalg's cholesky and inv by their gufuncs, the same bits, the
same errors, no warning; the public functions when the private parts are missing or differ."""
import warnings

import numpy as np
import pytest

from components import lapack


def _same(got, want):
    return (type(got) is type(want) and got.dtype == want.dtype and got.shape == want.shape
            and got.strides == want.strides and got.tobytes() == want.tobytes())


def test_the_gufuncs_are_used_with_this_numpy():
    # numpy 2.x: if this fails, the Estimator runs on the public functions (same bits,
    # ~3 us more per call): look at components.lapack._private_parts
    assert lapack.FAST
    assert lapack.cholesky_lower is not np.linalg.cholesky and lapack.inv is not np.linalg.inv


def test_random_matrices_give_the_public_functions_bytes():
    rng = np.random.default_rng(23)
    for k in range(600):
        n = 1 + k % 6
        a = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-6, 6)
        spd = a @ a.T + 10.0 ** rng.uniform(-12, 0) * np.abs(a).max() ** 2 * np.eye(n)
        if k % 3 == 0:
            spd = np.asfortranarray(spd)           # either layout
        assert _same(lapack.cholesky_lower(spd), np.linalg.cholesky(spd)), k
        assert _same(lapack.inv(a), np.linalg.inv(a)), k
        assert _same(lapack.inv(spd), np.linalg.inv(spd)), k


@pytest.mark.parametrize("errstate", [{}, {"invalid": "warn"}, {"all": "raise"}])
def test_failures_raise_numpys_error_and_warn_nothing(errstate):
    # the gufunc alone fails with NaN and the FP invalid flag: under numpy's default error
    # state a printed "RuntimeWarning: invalid value encountered in cholesky_lo"
    with warnings.catch_warnings(record=True) as issued, np.errstate(**errstate):
        warnings.simplefilter("always")
        before = np.geterr()
        with pytest.raises(np.linalg.LinAlgError, match="Matrix is not positive definite"):
            lapack.cholesky_lower(-np.eye(4))
        with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
            lapack.inv(np.ones((2, 2)))
        assert np.geterr() == before               # the caller's error state is kept
    assert [str(w.message) for w in issued] == []


@pytest.mark.parametrize("a", [
    np.array([[np.nan, 1.0], [1.0, 2.0]]),        # inv: NaNs, no error; cholesky: error
    np.array([[4.0, 1.0], [1.0, 3.0]], dtype=np.float32),
    np.array([[4, 1], [1, 3]]),
    np.stack([np.eye(2), -np.eye(2)]),              # a stack, the second one failing
    np.stack([np.eye(3), 2.0 * np.eye(3)]),
    np.zeros((0, 0)),
    np.ones((2, 3)),                                # not square
    pytest.param("matrix", marks=pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")),
    np.array([[4.0, 1.0], [1.0, 3.0]], dtype=">f8"),
    [[4.0, 1.0], [1.0, 3.0]],
])
def test_any_other_input_gets_what_the_public_function_gives(a):
    if isinstance(a, str):
        a = np.matrix([[4.0, 1.0], [1.0, 3.0]])    # a subclass
    for ours, public in ((lapack.cholesky_lower, np.linalg.cholesky),
                         (lapack.inv, np.linalg.inv)):
        try:
            want = public(a)
        except Exception as e:  # noqa: BLE001
            with pytest.raises(type(e), match=str(e).replace("(", r"\(").replace(")", r"\)")):
                ours(a)
        else:
            assert _same(ours(a), want)


_PRIVATE_PARTS = lapack._private_parts


def test_missing_or_different_private_parts_mean_the_public_functions(monkeypatch):
    public = (np.linalg.cholesky, np.linalg.inv, False)
    monkeypatch.setattr(lapack, "_private_parts", lambda: None)       # not in this numpy
    assert lapack._build() == public

    chol_lo, inverse, state, quiet = _PRIVATE_PARTS()
    upper = lambda a, signature: chol_lo(a, signature=signature).T.copy()  # noqa: E731
    monkeypatch.setattr(lapack, "_private_parts", lambda: (upper, inverse, state, quiet))
    assert lapack._build() == public                                  # other bytes

    with np.errstate(all="warn"):
        loud = state.get()
    monkeypatch.setattr(lapack, "_private_parts", lambda: (chol_lo, inverse, state, loud))
    assert lapack._build() == public                                  # failures not quiet

    monkeypatch.setattr(lapack, "_private_parts", _PRIVATE_PARTS)
    assert lapack._build()[2] is True
