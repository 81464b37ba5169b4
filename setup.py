"""Build the compiled kernels; everything else is in pyproject.toml.

``nocgym.sim._hardware`` is the physics-rate hardware loop; ``nocgym.controllers._nmpc``
the optimal control core, on Eigen (from the ``cmeel-eigen`` wheel, or the system's) and,
for the quadruped model, pinocchio's headers (from the ``pin`` wheel).
"""

import os
import sysconfig

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension, build_ext
from setuptools import setup


def eigen_include() -> str:
    candidates = [
        os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "include", "eigen3"),
        "/usr/include/eigen3",
        "/usr/local/include/eigen3",
    ]
    for path in candidates:
        if os.path.exists(os.path.join(path, "Eigen", "Dense")):
            return path
    raise RuntimeError(
        "Eigen 3 headers not found: pip install cmeel-eigen (or apt-get install libeigen3-dev)"
    )


def pinocchio_include() -> str:
    path = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "include")
    if not os.path.exists(os.path.join(path, "pinocchio", "multibody.hpp")):
        raise RuntimeError("pinocchio headers not found: pip install pin (before this package)")
    return path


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
FAST = ["-O3", "-march=native", "-DNDEBUG", "-DEIGEN_CACHEFRIENDLY_PRODUCT_THRESHOLD=16"]

ParallelCompile("NPY_NUM_BUILD_JOBS", default=2).install()

setup(
    ext_modules=[
        Pybind11Extension(
            "nocgym.sim._hardware",
            ["nocgym/sim/_hardware.cpp"],
            cxx_std=17,
            extra_compile_args=["-O3"],
        ),
        Pybind11Extension(
            "nocgym.controllers._nmpc",
            ["nocgym/controllers/cpp/bindings.cpp", "nocgym/controllers/cpp/quadruped.cpp"],
            include_dirs=[eigen_include(), pinocchio_include(), "nocgym/controllers/cpp"],
            depends=[
                os.path.join("nocgym/controllers/cpp", f)
                for f in sorted(os.listdir("nocgym/controllers/cpp"))
            ],
            cxx_std=17,
            # OpenMP: the solvers linearize the nodes in parallel.
            extra_compile_args=FAST + PINOCCHIO + ["-fopenmp"],
            extra_link_args=["-fopenmp"],
        ),
    ],
    cmdclass={"build_ext": build_ext},
)
