"""nocgym as a user installs it, and its light import.

The ``packaging`` test builds the sdist, then the wheel from it with build isolation (the
build requirements of pyproject.toml in a throwaway env, as ``pip install .`` does),
installs the wheel with its pinned dependencies into a fresh venv and runs an env and the
NMPC from there, outside the source tree. It takes minutes (the kernels compile);
``-m "not packaging"`` leaves it out.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tarfile
import tempfile
import threading
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest

import nocgym
from nocgym.envs import registration

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("dm_control", "pinocchio", "cv2", "scipy", "mujoco", "torch", "matplotlib")


def run_python(code: str, *args: str, python: str = sys.executable, **kwargs) -> str:
    out = subprocess.run(
        [python, "-c", code, *args], capture_output=True, text=True, check=False, **kwargs
    )
    assert out.returncode == 0, out.stderr[-4000:]
    return out.stdout


def test_import_nocgym_loads_no_env_module_or_heavy_dependency():
    code = (
        "import sys, json, gymnasium as gym, nocgym\n"
        "assert 'nocgym/HyQ-Trot-v0' in gym.registry\n"
        "print(json.dumps(sorted(sys.modules)))"
    )
    loaded = set(json.loads(run_python(code, cwd=ROOT)))
    assert not loaded & set(HEAVY), loaded & set(HEAVY)
    assert not any(m.startswith("nocgym.envs.") and m != "nocgym.envs.registration" for m in loaded)
    # and gym.make imports what the env needs
    code = (
        "import sys, gymnasium as gym, nocgym\n"
        "gym.make('nocgym/Joint-v0')\n"
        "print('dm_control' in sys.modules, 'nocgym.envs.joint' in sys.modules)"
    )
    assert run_python(code, cwd=ROOT).split() == ["True", "True"]


def test_every_registration_matches_its_env_module_and_resolves():
    modules = {reg.entry_point.split(":")[0] for reg in nocgym.ENVS.values()}
    for name in modules:
        module = importlib.import_module(name)
        ids = {i for i, reg in nocgym.ENVS.items() if reg.entry_point.startswith(name + ":")}
        # What the module declares of itself (where it still does) is what is registered.
        own = getattr(module, "REGISTRATIONS", None)
        if own is not None:
            assert own == {i: nocgym.ENVS[i] for i in ids}, name
    for env_id, reg in nocgym.ENVS.items():
        module, cls = reg.entry_point.split(":")
        assert isinstance(getattr(importlib.import_module(module), cls), type), env_id
        ref_module, ref_cls = reg.reference.split(":")
        assert callable(getattr(importlib.import_module(ref_module), ref_cls)), env_id


def test_every_id_has_its_episode_length_in_the_gymnasium_spec():
    for env_id, reg in nocgym.ENVS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == reg.max_episode_steps, env_id
        assert spec.entry_point == reg.entry_point and spec.kwargs == reg.kwargs
    env = gym.make("nocgym/Hexrotor-Window-v0")
    assert env.spec.max_episode_steps == nocgym.ENVS["nocgym/Hexrotor-Window-v0"].max_episode_steps
    assert gym.make("nocgym/Joint-v0", max_episode_steps=5).spec.max_episode_steps == 5


def test_a_registration_refuses_a_bad_entry_point_or_episode_length():
    with pytest.raises(ValueError, match="entry_point"):
        registration.Registration("nocgym.envs.joint.JointEnv", max_episode_steps=10)
    with pytest.raises(ValueError, match="max_episode_steps must be an int >= 1"):
        registration.Registration("nocgym.envs.joint:JointEnv", max_episode_steps=0)


def data_files() -> list[str]:
    """The package's tracked files that are not Python or C++ sources."""
    out = subprocess.run(
        ["git", "ls-files", "nocgym"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    return [
        f
        for f in out.stdout.split()
        if Path(f).suffix not in (".py", ".cpp", ".md") and not Path(f).name.startswith(".")
    ]


def source_copy(dest: Path) -> Path:
    """The work tree's files that git does not ignore: the source, without build outputs."""
    files = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.split(b"\0")
    for name in filter(None, files):
        src, dst = ROOT / name.decode(), dest / name.decode()
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(src.read_bytes())
    return dest


class BackgroundBuild:
    """The packaging test's slow part (sdist, isolated wheel build, fresh venv install),
    started when the test is collected and run beside the rest of the suite.

    The suite is mostly serial, so one core is idle most of the time; the compile takes
    that core (at a lower priority) instead of minutes of its own at the end. The
    test runs last and waits for the result.
    """

    def __init__(self) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="nocgym-packaging-"))
        self.env = {k: v for k, v in os.environ.items() if k not in ("NOCGYM_NATIVE", "PYTHONPATH")}
        self._result: dict | None = None
        self._error: BaseException | None = None
        self._children: list[subprocess.Popen] = []
        self._thread = threading.Thread(target=self._run, name="packaging-build", daemon=True)
        self._thread.start()

    def _call(self, cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
        child = subprocess.Popen(
            ["nice", "-n", "10", *cmd], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, env=self.env, **kwargs,
        )
        self._children.append(child)
        out, _ = child.communicate()
        return subprocess.CompletedProcess(cmd, child.returncode, out)

    def _run(self) -> None:
        try:
            self._result = self._build()
        except BaseException as error:  # re-raised in the test, skips included
            self._error = error

    def _build(self) -> dict:
        tmp, dist = self.tmp, self.tmp / "dist"
        data = data_files()
        src = source_copy(tmp / "src")
        # The sdist, as `python -m build` makes it first.
        code = (
            "import sys; "
            "from setuptools import build_meta as b; print(b.build_sdist(sys.argv[1]))"
        )
        made = self._call([sys.executable, "-c", code, str(dist)], cwd=src)
        if made.returncode:
            raise AssertionError(f"the sdist did not build:\n{made.stdout[-4000:]}")
        sdist = dist / made.stdout.strip().splitlines()[-1]
        # The wheel from the sdist, its build requirements in an isolated env (pip's default).
        build = self._call(
            [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w", str(dist), str(sdist)],
            cwd=tmp,
        )
        if build.returncode:
            raise AssertionError(f"the wheel did not build:\n{build.stdout[-6000:]}")
        (wheel,) = dist.glob("nocgym-*.whl")
        # A fresh venv, the wheel and its pinned dependencies (from pip's cache where it has them).
        venv = tmp / "venv"
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
        python = str(venv / "bin" / "python")
        pip = [sys.executable, "-m", "pip", "--python", python, "install", "-q"]
        install = self._call([*pip, "-c", str(ROOT / "constraints.txt"), str(wheel)])
        if install.returncode:
            raise AssertionError(f"the wheel did not install:\n{install.stdout[-3000:]}")
        return {"data": data, "sdist": sdist, "build_log": build.stdout, "wheel": wheel,
                "venv": venv, "python": python}

    def result(self) -> dict:
        self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._result is not None
        return self._result

    def close(self) -> None:
        for child in self._children:
            if child.poll() is None:
                child.kill()
        self._thread.join(timeout=10)
        shutil.rmtree(self.tmp, ignore_errors=True)


BUILD: BackgroundBuild | None = None


def start_background_build() -> None:
    """Called by conftest.py once the packaging test is collected."""
    global BUILD
    if BUILD is None:
        BUILD = BackgroundBuild()


def stop_background_build() -> None:
    global BUILD
    if BUILD is not None:
        BUILD.close()
        BUILD = None


@pytest.mark.packaging
def test_the_wheel_builds_in_isolation_installs_and_runs_outside_the_tree(tmp_path):
    start_background_build()  # normally already running since collection
    assert BUILD is not None
    built = BUILD.result()
    data, sdist, wheel, env = built["data"], built["sdist"], built["wheel"], BUILD.env
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for need in ["LICENSE", "setup.py", "pyproject.toml", "nocgym/py.typed",
                 "nocgym/sim/_hardware.cpp", "nocgym/controllers/cpp/quadruped.cpp", *data]:
        assert need in names, f"{need} is not in the sdist"
    assert "pip-build-env" in built["build_log"]  # built here, in an isolated build env
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        meta = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: BSD-3-Clause" in meta and "License-File: LICENSE" in meta
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "nocgym/py.typed" in names
    assert any(n.startswith("nocgym/controllers/_nmpc.") and n.endswith(".so") for n in names)
    assert any(n.startswith("nocgym/sim/_hardware.") and n.endswith(".so") for n in names)
    missing = [f for f in data if f not in names]
    assert not missing, f"data files not in the wheel: {missing}"
    if platform.machine() == "x86_64":  # portable: baseline x86-64, no AVX (ymm) code
        unpacked = tmp_path / "unpacked"
        with zipfile.ZipFile(wheel) as z:
            z.extractall(unpacked)
        for so in unpacked.glob("nocgym/**/*.so"):
            asm = subprocess.run(
                ["objdump", "-d", "--no-show-raw-insn", str(so)],
                capture_output=True, text=True, check=True,
            ).stdout
            assert "ret" in asm and "%ymm" not in asm, f"{so.name} is not portable"

    venv, python = built["venv"], built["python"]
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = """
import json, sys, time
t = time.perf_counter()
import nocgym
light = time.perf_counter() - t
heavy = [m for m in ("dm_control", "pinocchio", "cv2") if m in sys.modules]
import gymnasium as gym
import numpy as np
from nocgym.controllers import MPCPolicy
from nocgym.controllers import _nmpc
from nocgym.sim import _hardware
out = {"nocgym": nocgym.__file__, "nmpc": _nmpc.__file__, "hardware": _hardware.__file__,
       "heavy_at_import": heavy, "import_s": light, "build": _nmpc.build}
for env_id, kwargs in [("nocgym/Hexrotor-Hover-v0", {}), ("nocgym/HyQ-Stand-v0",
                                                             {"action_mode": "pd_ff"})]:
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    policy = MPCPolicy(env)
    policy.reset(0)
    action = policy.act(obs)
    obs, reward, terminated, truncated, info = env.step(action)
    out[env_id] = {"shape_ok": action.shape == env.action_space.shape,
                   "finite": bool(np.isfinite(action).all() and np.isfinite(obs).all()
                                  and np.isfinite(reward)),
                   "steps": env.spec.max_episode_steps, "over": terminated or truncated}
print(json.dumps(out))
"""
    result = json.loads(run_python(code, python=python, cwd=work, env=env).splitlines()[-1])
    site = str(venv)
    for key in ("nocgym", "nmpc", "hardware"):
        assert result[key].startswith(site) and not result[key].startswith(str(ROOT)), result
    assert result["heavy_at_import"] == []
    if platform.machine() == "x86_64":  # the module says what it was compiled for
        assert not {"avx", "avx2", "fma"} & set(result["build"]["instruction_sets"]), result
    assert result["build"]["openmp"] is True and result["build"]["eigen"].startswith("3."), result
    for env_id in ("nocgym/Hexrotor-Hover-v0", "nocgym/HyQ-Stand-v0"):
        r = result[env_id]
        assert r["shape_ok"] and r["finite"] and not r["over"], (env_id, r)
        assert r["steps"] == nocgym.ENVS[env_id].max_episode_steps
