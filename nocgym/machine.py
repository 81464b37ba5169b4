"""What machine a figure was measured on: the CPU's model name, for results and sidecars."""

from __future__ import annotations

import platform


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` knows.

    Timings and training wall times are only comparable on one CPU model; the
    architecture alone (``x86_64``) does not tell two machines apart.
    """
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
