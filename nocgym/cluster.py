"""Ray, as the benchmark runner and the training sweeps use it."""

from __future__ import annotations

from typing import Any


def connect_ray(workers: int, address: str | None) -> tuple[Any, bool]:
    """Ray, connected: to ``address``, or to a local cluster of ``workers`` CPUs.

    Returns the ``ray`` module and whether this call started the connection (the caller
    then shuts it down). Quiet: no dashboard, no worker logs on the driver.
    """
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install 'nocgym[ray]'") from None
    if ray.is_initialized():
        return ray, False
    if address is None:
        ray.init(
            num_cpus=workers,
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
        )
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    return ray, True
