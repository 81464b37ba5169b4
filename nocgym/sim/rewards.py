"""Bounded reward shapes for the tasks: dense, in [0, 1] per unit of time.

``tolerance`` and ``long_tail_tolerance`` are dm_control's tolerance
(``dm_control.utils.rewards.tolerance`` with ``value_at_margin=0.1`` and
``sigmoid="gaussian"`` or ``"long_tail"``) for one scalar, written with ``math`` because
they run once per control step at up to 1 kHz, where the numpy version costs half a
step. ``tests/test_rewards.py`` checks them against dm_control's.

The Gaussian is flat a few margins out; the long tail (``1 / (1 + z^2)``) still slopes
there, so that a policy that has drifted far from its goal is still pulled back.
"""

from __future__ import annotations

import math

_SCALE = math.sqrt(-2.0 * math.log(0.1))  # the Gaussian is 0.1 one margin out
_LONG_TAIL_SCALE = 3.0  # sqrt(1 / 0.1 - 1): the long tail is 0.1 one margin out


def tolerance(x: float, bound: float, margin: float) -> float:
    """1 for ``|x| <= bound``, then a Gaussian in ``|x| - bound`` that is 0.1 at ``margin``."""
    d = abs(x) - bound
    if d <= 0.0:
        return 1.0
    z = d * _SCALE / margin
    return math.exp(-0.5 * z * z)


def long_tail_tolerance(x: float, bound: float, margin: float) -> float:
    """1 for ``|x| <= bound``, then ``1 / (1 + z^2)`` in ``z = 3 (|x| - bound) / margin``:
    0.1 at ``margin``, 0.012 at three margins, and still sloping beyond."""
    d = abs(x) - bound
    if d <= 0.0:
        return 1.0
    z = d * _LONG_TAIL_SCALE / margin
    return 1.0 / (1.0 + z * z)
