"""Test setup: headless rendering must be chosen before mujoco is first imported, and the
packaging test's wheel build starts at collection so that it runs beside the other tests."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

_packaging_module = None


def pytest_collection_modifyitems(config, items):
    global _packaging_module
    packaging = [item for item in items if item.get_closest_marker("packaging")]
    if not packaging or config.option.collectonly:
        return
    # Last, so that the build has the whole suite's time to finish on the idle core.
    items[:] = [item for item in items if not item.get_closest_marker("packaging")] + packaging
    _packaging_module = packaging[0].module
    _packaging_module.start_background_build()


def pytest_sessionfinish(session, exitstatus):
    if _packaging_module is not None:
        _packaging_module.stop_background_build()
