"""The bounded reward shapes agree with dm_control's."""

import numpy as np
import pytest
from dm_control.utils import rewards as dm

from nocgym.sim.rewards import long_tail_tolerance, tolerance


@pytest.mark.parametrize("bound", [0.0, 0.005, 0.3])
@pytest.mark.parametrize("margin", [0.01, 0.1, 2.0])
def test_tolerance_is_dm_controls_gaussian_tolerance(bound, margin):
    for x in np.linspace(-3 * (bound + margin), 3 * (bound + margin), 41):
        expected = float(dm.tolerance(x, bounds=(-bound, bound), margin=margin))
        assert tolerance(float(x), bound, margin) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert tolerance(bound + margin, bound, margin) == pytest.approx(0.1)
    assert tolerance(0.0, bound, margin) == 1.0


@pytest.mark.parametrize("bound", [0.0, 0.005, 0.3])
@pytest.mark.parametrize("margin", [0.01, 0.1, 2.0])
def test_long_tail_tolerance_is_dm_controls_long_tail(bound, margin):
    for x in np.linspace(-10 * (bound + margin), 10 * (bound + margin), 41):
        expected = float(
            dm.tolerance(x, bounds=(-bound, bound), margin=margin, sigmoid="long_tail")
        )
        got = long_tail_tolerance(float(x), bound, margin)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert long_tail_tolerance(bound + margin, bound, margin) == pytest.approx(0.1)
    # Five margins out the Gaussian is flat; the long tail still pulls.
    far = bound + 5 * margin
    assert tolerance(far, bound, margin) < 1e-12 < 1e-3 < long_tail_tolerance(far, bound, margin)
