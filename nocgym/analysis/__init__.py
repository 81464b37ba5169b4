"""Stability analysis of the one-DoF joint loop of Paper VI (actuator dynamics and delay)."""

from nocgym.analysis.figures import paper6_figures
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
from nocgym.analysis.sampled_loop import SampledJointLoop

__all__ = [
    "FrequencyResponse",
    "JointLoop",
    "Margins",
    "SampledJointLoop",
    "format_margin_table",
    "gain_margin",
    "margins",
    "paper6_figures",
    "paper6_presets",
    "phase_margin",
    "sensitivity_peak",
]
