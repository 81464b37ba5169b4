"""Bounded reward shapes for the tasks: dense, in [0, 1] per unit of time.

``tolerance`` is dm_control's Gaussian tolerance (``dm_control.utils.rewards.tolerance``
with ``sigmoid="gaussian"``, ``value_at_margin=0.1``) for one scalar, written with
``math`` because it runs once per control step at up to 1 kHz, where the numpy version
costs half a step. ``tests/test_rewards.py`` checks it against dm_control's.
"""

from __future__ import annotations

import math

_SCALE = math.sqrt(-2.0 * math.log(0.1))  # the Gaussian is 0.1 one margin out


def tolerance(x: float, bound: float, margin: float) -> float:
    """1 for ``|x| <= bound``, then a Gaussian in ``|x| - bound`` that is 0.1 at ``margin``."""
    d = abs(x) - bound
    if d <= 0.0:
        return 1.0
    z = d * _SCALE / margin
    return math.exp(-0.5 * z * z)
