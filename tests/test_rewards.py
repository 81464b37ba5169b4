"""The bounded reward shapes agree with dm_control's."""

import numpy as np
import pytest
from dm_control.utils import rewards as dm

from nocgym.sim.rewards import tolerance


@pytest.mark.parametrize("bound", [0.0, 0.005, 0.3])
@pytest.mark.parametrize("margin", [0.01, 0.1, 2.0])
def test_tolerance_is_dm_controls_gaussian_tolerance(bound, margin):
    for x in np.linspace(-3 * (bound + margin), 3 * (bound + margin), 41):
        expected = float(dm.tolerance(x, bounds=(-bound, bound), margin=margin))
        assert tolerance(float(x), bound, margin) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert tolerance(bound + margin, bound, margin) == pytest.approx(0.1)
    assert tolerance(0.0, bound, margin) == 1.0
