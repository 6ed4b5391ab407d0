"""Results stay what they were before the one-pattern refactor (issue #11).

``data/golden_results.npz`` holds representative small runs of every model
(FHN by all three schemes, HH, calcium, Huxley FTFS and characteristic lines,
P and dP/dF of eight named material sets, RK shape functions, SCNI gradients,
a mechanics solve with a traction and a follower pressure) computed by the
build of the last main before the refactor (dec7453) through its old API
(``tests/python/_golden_cases.py --old-api``). On this machine the refactored
code reproduces every array bit for bit (checked when the file was written);
the test allows 1e-12 of each array's largest entry, so that the last bits a
different CPU's vector path (GCC target_clones) may change do not fail it,
while any change of the numerics does.
"""
import pathlib

import numpy as np
import pytest

from _golden_cases import cases

GOLDEN = np.load(pathlib.Path(__file__).parent / "data" / "golden_results.npz")


@pytest.fixture(scope="module")
def now():
    return cases()


def test_golden_file_covers_every_case(now):
    assert sorted(now) == sorted(GOLDEN.files)


@pytest.mark.parametrize("name", GOLDEN.files)
def test_results_match_the_pre_refactor_build(now, name):
    old, new = GOLDEN[name], now[name]
    assert new.shape == old.shape
    scale = max(float(np.max(np.abs(old))), 1e-300)
    err = float(np.max(np.abs(new - old))) / scale
    assert err <= 1e-12, f"{name}: max difference {err:.3e} of the array's largest entry"
