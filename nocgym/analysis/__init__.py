"""Stability analysis of the one-DoF joint loop of Paper VI (actuator dynamics and delay).

``paper6_figures`` is loaded on first use so that the margin functions work without matplotlib.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from nocgym.analysis.joint_loop import JointLoop, paper6_presets
from nocgym.analysis.margins import (
    FrequencyResponse,
    Margins,
    format_margin_table,
    gain_margin,
    margins,
    phase_margin,
    sensitivity_peak,
)

if TYPE_CHECKING:
    from nocgym.analysis.figures import paper6_figures

__all__ = [
    "FrequencyResponse",
    "JointLoop",
    "Margins",
    "format_margin_table",
    "gain_margin",
    "margins",
    "paper6_figures",
    "paper6_presets",
    "phase_margin",
    "sensitivity_peak",
]


def __getattr__(name: str) -> Any:
    if name == "paper6_figures":
        from nocgym.analysis.figures import paper6_figures

        return paper6_figures
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
