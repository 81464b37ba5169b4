"""The CPU name results and sidecars record (nocgym.machine)."""

from pathlib import Path

from nocgym.machine import cpu_model


def test_cpu_model_is_the_model_name_of_cpuinfo_where_there_is_one():
    name = cpu_model()
    assert isinstance(name, str) and name
    info = Path("/proc/cpuinfo")
    if info.exists():
        names = [ln.split(":", 1)[1].strip() for ln in info.read_text().splitlines()
                 if ln.startswith("model name")]  # fmt: skip
        if names:
            assert name == names[0]
