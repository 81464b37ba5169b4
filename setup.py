"""Build the compiled kernels; everything else is in pyproject.toml.

``nocgym.sim._hardware`` is the physics-rate hardware loop; ``nocgym.controllers._nmpc``
the optimal control core, on Eigen (from the ``cmeel-eigen`` wheel, or the system's) and,
for the quadruped model, pinocchio's headers (from the ``libpinocchio`` wheel, used
header-only). The headers are looked up on the build interpreter's ``sys.path``, so that
an isolated build (``pip install .``, ``python -m build``) finds the ones of its own
build environment, and a ``--no-build-isolation`` build those of the target venv.

Environment:
  NOCGYM_NATIVE=1        compile for this machine's CPU (``-march=native``): faster
                         solvers, but the result runs only on CPUs like it. Default:
                         portable (baseline x86-64 / aarch64) code.
  NPY_NUM_BUILD_JOBS=N   translation units compiled in parallel (default: CPU count).
"""

import os
import sys
from pathlib import Path

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension, build_ext
from setuptools import setup

CPP = Path("nocgym/controllers/cpp")


def cmeel_includes() -> list[Path]:
    """``cmeel.prefix/include`` of every site directory the build interpreter sees."""
    found = []
    for entry in sys.path:
        include = Path(entry or ".") / "cmeel.prefix" / "include"
        if include.is_dir() and include not in found:
            found.append(include)
    return found


def eigen_include() -> str:
    candidates = [p / "eigen3" for p in cmeel_includes()]
    candidates += [Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3")]
    for path in candidates:
        if (path / "Eigen" / "Dense").exists():
            return str(path)
    raise RuntimeError(
        "Eigen 3 headers not found on sys.path (cmeel.prefix/include/eigen3) or in "
        "/usr/include/eigen3: pip install cmeel-eigen, or build with build isolation"
    )


def pinocchio_include() -> str:
    for path in cmeel_includes():
        if (path / "pinocchio" / "multibody.hpp").exists() and (path / "boost").is_dir():
            return str(path)
    raise RuntimeError(
        "pinocchio headers not found on sys.path (cmeel.prefix/include/pinocchio): "
        "pip install libpinocchio, or build with build isolation"
    )


def native() -> bool:
    value = os.environ.get("NOCGYM_NATIVE", "0")
    if value not in ("0", "1"):
        raise ValueError(f"NOCGYM_NATIVE must be 0 or 1, got {value!r}")
    return value == "1"


# What pinocchio's CMake config asks of its users (its joint variant is wider than
# boost's defaults).
PINOCCHIO = [
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
]

# The solvers' matrices are 2-12 wide: Eigen's default sends products from size 8 up
# to its blocked GEMM, whose packing costs more than the product at these sizes.
FAST = ["-O3", "-DNDEBUG", "-DEIGEN_CACHEFRIENDLY_PRODUCT_THRESHOLD=16"]
if native():
    FAST.append("-march=native")

ParallelCompile("NPY_NUM_BUILD_JOBS", default=0).install()

setup(
    ext_modules=[
        Pybind11Extension(
            "nocgym.controllers._nmpc",
            # The slowest translation unit first, so that it starts on a core of its own.
            [str(CPP / "quadruped.cpp"), str(CPP / "bindings.cpp")],
            include_dirs=[eigen_include(), pinocchio_include(), str(CPP)],
            depends=[str(p) for p in sorted(CPP.iterdir()) if p.suffix in (".hpp", ".cpp")],
            cxx_std=17,
            # OpenMP: the solvers linearize the nodes in parallel.
            extra_compile_args=FAST + PINOCCHIO + ["-fopenmp"],
            extra_link_args=["-fopenmp"],
        ),
        Pybind11Extension(
            "nocgym.sim._hardware",
            ["nocgym/sim/_hardware.cpp"],
            cxx_std=17,
            extra_compile_args=["-O3"],
        ),
    ],
    cmdclass={"build_ext": build_ext},
    # Both extensions at once (each compiles its own translation units in parallel too).
    options={"build_ext": {"parallel": os.cpu_count() or 1}},
)
