"""Derives the nominal ballbot model (thesis Paper I, eq. 3.6) and emits it as C++.

The model is the two rigid bodies of the thesis: a ball that rolls on the floor without
slip and without spinning about the vertical, and an upper body on it that turns about
the ball centre; no rolling friction, no actuator dynamics. Coordinates:

- ``q = [px, py, roll, pitch, yaw]``: ball centre position in the world, body
  orientation as Z-Y-X Euler angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (the env's
  ``attitude`` convention); ``qd`` their time derivatives;
- state ``x = [q, qd]`` (10), input ``u`` = the three wheel torques [N m];
- parameters ``p`` (``PARAMETERS``): ball radius, mass and inertia, body mass, principal
  inertia about its CoM and CoM height above the ball centre, gravity and the wheel
  torque map (body torque = ``torque_map @ u``, body frame; the ball gets its opposite).

Rolling gives the ball the angular velocity ``(-vy, vx, 0) / r_b`` (world). Lagrange's
equations with the wheel torques' virtual work give ``M(q) qdd = h(q, qd, u)``. The
header holds ``M`` and ``h`` after common-subexpression elimination and solves for
``qdd`` numerically (Cholesky); its Jacobian differentiates ``M qdd = h`` implicitly,
``d qdd/dq = M^-1 (dh/dq - d(M a)/dq |a=qdd)``, ``d qdd/dqd = M^-1 dh/dqd`` and
``d qdd/du = M^-1 dh/du``, with the partials generated here. The Jacobian's partials
are linear in ``a = qdd``; their parts free of ``a`` are generated with ``M`` and ``h``
(one block, shared subexpressions), the terms in ``a`` added after the solve, and one
solve with ``M`` takes all 13 columns at once. Every expression is a sum over monomials
of the rates and torques before elimination, which takes about half the operations.

``python -m nocgym.controllers.models.ballbot_codegen`` rewrites
``nocgym/controllers/cpp/ballbot_model.hpp``; ``generate_header()`` returns its text.
``reference()`` is a numpy evaluation of the same ``M`` and ``h`` for tests.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.cxx import CXX11CodePrinter

HEADER_PATH = Path(__file__).resolve().parents[1] / "cpp" / "ballbot_model.hpp"

# The parameter vector p, in order (name, unit, meaning).
PARAMETERS: tuple[tuple[str, str, str], ...] = (
    ("ball_radius", "m", "ball radius r_b"),
    ("ball_mass", "kg", "ball mass"),
    ("ball_inertia", "kg m^2", "ball inertia about any axis through its centre"),
    ("body_mass", "kg", "upper body mass"),
    ("body_ixx", "kg m^2", "body principal inertia about its CoM, body x"),
    ("body_iyy", "kg m^2", "body principal inertia about its CoM, body y"),
    ("body_izz", "kg m^2", "body principal inertia about its CoM, body z"),
    ("body_com_height", "m", "body CoM above the ball centre along the body z axis"),
    ("gravity", "m/s^2", "gravitational acceleration (along world -z)"),
    *(
        (f"torque_map_{i}{j}", "1", f"torque_map[{i}][{j}], body torque = torque_map @ u")
        for i in range(3)
        for j in range(3)
    ),
)
STATE = ("px", "py", "roll", "pitch", "yaw", "vx", "vy", "roll_rate", "pitch_rate", "yaw_rate")
NQ, NU = 5, 3
ROW = 16  # the 2 NQ + NU = 13 partials of a row of M qdd = h, padded for SIMD


# Polynomial arithmetic: every quantity of the model is a polynomial in the parameters,
# 1 / r_b, the sines and cosines of the angles, the rates, the torques (and qdd in the
# Jacobian). Sparse polynomials over the rationals derive and differentiate in a fraction
# of the time general sympy expressions take, and sin^2 + cos^2 = 1 can be applied
# exactly by division.
_ANGLES = ("roll", "pitch", "yaw")
_RING_NAMES = (
    *(name for name, _, _ in PARAMETERS),
    "inv_ball_radius",
    *(f"{k}_{a}" for a in _ANGLES for k in ("s", "c")),
    *STATE[NQ:],
    *(f"body_torque_{k}" for k in "xyz"),
    *(f"a{i}" for i in range(NQ)),
)
_Vec = list  # of ring elements
_Mat = list  # of rows


def _matmul(x: _Mat, y: _Mat) -> _Mat:
    return [
        [sum((r[k] * y[k][j] for k in range(len(y))), 0 * r[0]) for j in range(len(y[0]))]
        for r in x
    ]


def _matvec(x: _Mat, v: _Vec) -> _Vec:
    return [sum((r[k] * v[k] for k in range(len(v))), 0 * r[0]) for r in x]


def _dot(a: _Vec, b: _Vec) -> Any:
    return sum((x * y for x, y in zip(a, b, strict=True)), 0 * a[0])


@dataclass(frozen=True)
class Derivation:
    """The symbols and the equations of motion ``M qdd = h``, their partials and energies.

    Expressions use the symbols ``s_roll``, ``c_roll``, ..., ``inv_ball_radius`` and
    ``body_torque_x/y/z`` for ``sin(roll)``, ``cos(roll)``, ..., ``1 / ball_radius`` and
    ``torque_map @ u`` (``inputs`` maps each to its value); the C++ computes each once.
    ``g_q = dh/dq - d(M a)/dq``, ``g_qd = dh/dqd`` and ``g_u = dh/du``, with ``a``
    standing for ``qdd``: ``d qdd/d(q, qd, u) = M^-1 (g_q, g_qd, g_u)`` at ``a = qdd``
    (``M qdd = h`` differentiated implicitly).
    """

    p: tuple[sp.Symbol, ...]
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    inputs: dict[sp.Symbol, sp.Expr]
    M: sp.Matrix  # 5x5, symmetric, depends on p and q
    h: sp.Matrix  # 5, depends on p, q, qd and u
    g_q: sp.Matrix  # 5x5
    g_qd: sp.Matrix  # 5x5
    g_u: sp.Matrix  # 5x3
    kinetic: sp.Expr
    potential: sp.Expr  # body CoM height above the ball centre times its weight


@functools.cache
def derive() -> Derivation:
    """Lagrange's equations of the rolling ballbot in ``q = [px, py, roll, pitch, yaw]``."""
    ring, *gens = sp.polys.rings.ring(",".join(_RING_NAMES), sp.QQ)
    g = dict(zip(_RING_NAMES, gens, strict=True))
    m_s, i_s, m_b, i_x, i_y, i_z, com, grav = (g[name] for name, _, _ in PARAMETERS[1:9])
    inv_r = g["inv_ball_radius"]
    t_map = [[g[f"torque_map_{i}{j}"] for j in range(3)] for i in range(3)]
    sc = [(g[f"s_{a}"], g[f"c_{a}"]) for a in _ANGLES]
    (s_r, c_r), (s_p, c_p), (s_y, c_y) = sc
    qd = [g[name] for name in STATE[NQ:]]
    a = [g[f"a{i}"] for i in range(NQ)]
    one, zero = ring.one, ring.zero

    def dq(f: Any, i: int) -> Any:
        # d/d angle through its sine and cosine; nothing depends on the ball position.
        if i < 2:
            return zero
        s, c = sc[i - 2]
        return c * f.diff(s) - s * f.diff(c)

    rot = _matmul(
        _matmul(
            [[c_y, -s_y, zero], [s_y, c_y, zero], [zero, zero, one]],
            [[c_p, zero, s_p], [zero, one, zero], [-s_p, zero, c_p]],
        ),
        [[one, zero, zero], [zero, c_r, -s_r], [zero, s_r, c_r]],
    )
    # Body-frame angular velocity of Z-Y-X Euler angles: omega = E(roll, pitch) qd[2:].
    euler = [[one, zero, -s_p], [zero, c_r, s_r * c_p], [zero, -s_r, c_r * c_p]]
    omega = _matvec(euler, qd[2:])
    # Rolling without slip or spin: the ball turns with (-vy, vx, 0) / r_b.
    ball_omega = [-qd[1] * inv_r, qd[0] * inv_r, zero]
    # Body CoM velocity: v + R (omega x l e_z).
    v_rel = _matvec(rot, [com * omega[1], -com * omega[0], zero])
    half = sp.QQ(1, 2)
    kinetic = (
        half * (m_s + i_s * inv_r**2 + m_b) * (qd[0] ** 2 + qd[1] ** 2)
        + m_b * (qd[0] * v_rel[0] + qd[1] * v_rel[1])
        + half * m_b * com**2 * (omega[0] ** 2 + omega[1] ** 2)
        + half * (i_x * omega[0] ** 2 + i_y * omega[1] ** 2 + i_z * omega[2] ** 2)
    )
    # The CoM's height above the ball centre is l R[2, 2].
    potential = m_b * grav * com * rot[2][2]

    # Virtual power of the wheels: the body torque torque_map @ u (body frame, paired
    # with omega), its opposite on the ball (world frame R @ ..., paired with ball_omega).
    # It stays a symbol of its own in h, computed once in the C++.
    torque = [g[f"body_torque_{k}"] for k in "xyz"]
    power = _dot(torque, omega) - _dot(_matvec(rot, torque), ball_omega)

    mass = [[kinetic.diff(qd[i]).diff(qd[j]) for j in range(NQ)] for i in range(NQ)]
    momentum = _matvec(mass, qd)
    # d/dt (M qd) = M qdd + (d(M qd)/dq) qd; the rest of Lagrange's equations goes to h.
    h = [
        power.diff(qd[i])
        - sum((dq(momentum[i], j) * qd[j] for j in range(NQ)), zero)
        + dq(kinetic, i)
        - dq(potential, i)
        for i in range(NQ)
    ]
    m_a = _matvec(mass, a)
    g_q = [[dq(h[i], j) - dq(m_a[i], j) for j in range(NQ)] for i in range(NQ)]
    g_qd = [[h[i].diff(qd[j]) for j in range(NQ)] for i in range(NQ)]
    g_u = [
        [sum((h[i].diff(torque[k]) * t_map[k][j] for k in range(3)), zero) for j in range(NU)]
        for i in range(NQ)
    ]

    pythagoras = [s * s + c * c - 1 for s, c in sc]

    def expr(f: Any) -> sp.Expr:
        return f.rem(pythagoras).as_expr()

    def matrix(rows: _Mat) -> sp.Matrix:
        return sp.Matrix([[expr(f) for f in row] for row in rows])

    sym = {name: sp.Symbol(name) for name in (*_RING_NAMES, *(f"u{i}" for i in range(NU)))}
    q = sp.symbols(" ".join(STATE[:NQ]))
    inputs: dict[sp.Symbol, sp.Expr] = {sym["inv_ball_radius"]: 1 / sym["ball_radius"]}
    for i, k in enumerate("xyz"):
        inputs[sym[f"body_torque_{k}"]] = sum(
            sym[f"torque_map_{i}{j}"] * sym[f"u{j}"] for j in range(NU)
        )
    for angle, name in zip(q[2:], _ANGLES, strict=True):
        inputs[sym[f"s_{name}"]] = sp.sin(angle)
        inputs[sym[f"c_{name}"]] = sp.cos(angle)
    return Derivation(
        p=tuple(sym[name] for name, _, _ in PARAMETERS),
        q=q,
        qd=tuple(sym[name] for name in STATE[NQ:]),
        u=tuple(sym[f"u{i}"] for i in range(NU)),
        a=tuple(sym[f"a{i}"] for i in range(NQ)),
        inputs=inputs,
        M=matrix(mass),
        h=matrix([[f] for f in h]),
        g_q=matrix(g_q),
        g_qd=matrix(g_qd),
        g_u=matrix(g_u),
        kinetic=expr(kinetic),
        potential=expr(potential),
    )


# -- numpy reference ------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """numpy functions of the derived model, for tests and Python-side checks.

    ``mass(p, q)`` is ``M`` (5x5), ``forces(p, q, qd, u)`` is ``h`` (5),
    ``energy(p, q, qd)`` the kinetic plus potential energy [J], the potential measured
    from the ball centre's height (``m g l`` upright at rest).
    """

    mass: Callable[..., np.ndarray]
    forces: Callable[..., np.ndarray]
    energy: Callable[..., float]

    def flow(self, p: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Continuous-time ``xdot = [qd, qdd]`` with ``qdd = M^-1 h``."""
        q, qd = x[:NQ], x[NQ:]
        m = np.asarray(self.mass(p, q), dtype=float)
        h = np.asarray(self.forces(p, q, qd, u), dtype=float).reshape(NQ)
        return np.concatenate([qd, np.linalg.solve(m, h)])


@functools.cache
def reference() -> Reference:
    """The numpy evaluation of ``derive()`` (sympy ``lambdify``)."""
    d = derive()

    def fn(args: tuple[Any, ...], expr: Any) -> Callable[..., Any]:
        # Each tuple of symbols is one array argument, unpacked by lambdify.
        return sp.lambdify(args, sp.sympify(expr).xreplace(d.inputs), "numpy", cse=True)

    mass = fn((d.p, d.q), d.M)
    forces = fn((d.p, d.q, d.qd, d.u), d.h)
    energy = fn((d.p, d.q, d.qd), d.kinetic + d.potential)
    return Reference(
        mass=lambda p_, q_: np.asarray(mass(p_, q_), dtype=float),
        forces=lambda p_, q_, qd_, u_: np.asarray(forces(p_, q_, qd_, u_), dtype=float).ravel(),
        energy=lambda p_, q_, qd_: float(np.asarray(energy(p_, q_, qd_)).squeeze()),
    )


# -- C++ emission ---------------------------------------------------------------------
class _Printer(CXX11CodePrinter):
    """C++ with small integer powers written out as products (no std::pow calls)."""

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exp = expr.base, expr.exp
        if exp.is_Integer and 1 < abs(int(exp)) <= 4:
            b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"] + 1)
            prod = "*".join([b] * abs(int(exp)))
            return f"({prod})" if exp > 0 else f"1.0/({prod})"
        if exp == -1:
            return f"1.0/{self.parenthesize(base, sp.printing.precedence.PRECEDENCE['Mul'] + 1)}"
        return super()._print_Pow(expr)


def _block(
    d: Derivation,
    outputs: list[tuple[str, sp.Expr]],
    extra: dict[sp.Symbol, str],
    prefix: str,
) -> list[str]:
    """C++ statements computing ``target = expr`` for all outputs, with shared cse terms.

    ``extra`` maps further input symbols to their C++ names (e.g. ``a0 -> a[0]``).
    """
    printer = _Printer()
    exprs = [sp.sympify(e) for _, e in outputs]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), optimizations="basic")
    names: dict[sp.Symbol, str] = {}
    for i, s in enumerate(d.p):
        names[s] = f"p[{i}]"
    for i, s in enumerate((*d.q, *d.qd)):
        names[s] = f"x[{i}]"
    for i, s in enumerate(d.u):
        names[s] = f"u[{i}]"
    names.update(extra)
    used = set().union(*(e.free_symbols for e in exprs))
    derived = [(k, v) for k, v in d.inputs.items() if k in used and k not in extra]
    used |= set().union(*(v.free_symbols for _, v in derived))
    angles = {a: sp.Symbol(names[a]) for a in d.q}
    lines = []
    # Inputs by name, so that the generated code reads like the derivation.
    for s in (*d.p, *d.qd, *d.u, *extra):
        if s in used and s in names:
            lines.append(f"const double {s} = {names[s]};")
    # 1 / r_b and the body torques, once.
    for sym, value in derived:
        lines.append(f"const double {sym} = {printer.doprint(value.xreplace(angles))};")
    for sym, e in subs:
        lines.append(f"const double {sym} = {printer.doprint(e)};")
    for (target, _), e in zip(outputs, reduced, strict=True):
        lines.append(f"{target} = {printer.doprint(e)};")
    return lines


def _indent(lines: list[str], n: int = 2) -> str:
    return "\n".join(" " * n + line for line in lines)


def _collected(e: sp.Expr) -> sp.Expr:
    """``e`` as a sum over monomials of the rates and body torques (cse then shares
    their trigonometric and inertial coefficients): about 40 % fewer operations."""
    d = derive()
    return sp.collect(sp.expand(e), [*d.qd, *(s for s in d.inputs if s.name.startswith("body"))])


def generate_header() -> str:
    """The text of ``ballbot_model.hpp``, deterministic for a given sympy version."""
    d = derive()
    mh = [(f"m[{5 * i + j}]", d.M[i, j]) for i in range(NQ) for j in range(i + 1)]
    mh += [(f"h[{i}]", d.h[i]) for i in range(NQ)]
    # g_q is linear in a = qdd: g_q = g0 + sum_j a_j dg_q/da_j. The parts that do not
    # depend on a are computed with M and h, before the solve gives a. Row i of g holds
    # row i of [g0, g_qd, g_u], so that one solve with M gives every column.
    no_a = {s: 0 for s in d.a}
    jac = [(f"g[{ROW * i + j}]", d.g_q[i, j].xreplace(no_a)) for i in range(NQ) for j in range(NQ)]
    jac += [(f"g[{ROW * i + NQ + j}]", d.g_qd[i, j]) for i in range(NQ) for j in range(NQ)]
    jac += [(f"g[{ROW * i + 2 * NQ + j}]", d.g_u[i, j]) for i in range(NQ) for j in range(NU)]
    # Only the angles' columns: nothing depends on the ball position.
    jac += [
        (f"ga[{15 * k + 3 * i + j - 2}]", d.g_q[i, j].diff(d.a[k]))
        for k in range(NQ)
        for i in range(NQ)
        for j in range(2, NQ)
    ]
    # Every entry is written, zeros included: no array needs clearing first.
    jac = [(t, _collected(e)) for t, e in mh + jac]
    pad = range(2 * NQ + NU, ROW)
    jac += [(f"g[{ROW * i + j}]", sp.Integer(0)) for i in range(NQ) for j in pad]
    mh = [(t, _collected(e)) for t, e in mh]
    # The sines and cosines come in computed (sc), once per evaluation.
    trig = {
        sp.Symbol(f"{k}_{angle}"): f"sc[{2 * i + j}]"
        for i, angle in enumerate(_ANGLES)
        for j, k in enumerate("sc")
    }
    params = "\n".join(
        f"//   p[{i:2d}] {name:16s} [{unit}] {meaning}"
        for i, (name, unit, meaning) in enumerate(PARAMETERS)
    )
    return _TEMPLATE.format(
        sympy=sp.__version__,
        np=len(PARAMETERS),
        params=params,
        state=", ".join(STATE),
        row=ROW,
        mass_forces=_indent(_block(d, mh, trig, "t")),
        partials=_indent(_block(d, jac, trig, "t")),
    )


_TEMPLATE = """\
// Generated by nocgym/controllers/models/ballbot_codegen.py (sympy {sympy}); do not edit.
// Regenerate with: python -m nocgym.controllers.models.ballbot_codegen
//
// Nominal model of the ballbot Rezero (thesis Paper I, eq. 3.6): ball rolling on the
// floor without slip and without spin about the vertical, upper body turning about the
// ball centre, wheel torques between them; no rolling friction, no actuator dynamics.
//
// State x (NX = 10): {state}
//   ball centre position [m] in the world, body Z-Y-X Euler angles [rad]
//   (R = Rz(yaw) Ry(pitch) Rx(roll)), then their time derivatives.
// Input u (NU = 3): wheel torques [N m]; the body gets torque_map @ u (body frame) about
//   the ball centre, the ball its opposite.
// Parameters p (NP = {np}):
{params}
//
// flow: xdot = [qd, qdd] with M(q) qdd = h(q, qd, u) solved by Cholesky. jacobian:
// df/dx (NX x NX) and df/du (NX x NU), column-major, exact by implicit differentiation
// of M qdd = h. M is singular at pitch = +-pi/2 (Euler angles), where results are NaN.
#pragma once

#include <cmath>

namespace nocgym::ballbot {{

constexpr int NX = 10, NU = 3, NP = {np};

namespace detail {{

// sc = sin and cos of roll, pitch and yaw (x[2], x[3], x[4]), in that order.
inline void angles(const double* x, double* sc) {{
  for (int i = 0; i < 3; ++i) {{
    sc[2 * i] = std::sin(x[2 + i]);
    sc[2 * i + 1] = std::cos(x[2 + i]);
  }}
}}

// M (lower triangle of the row-major 5x5 m) and h of M qdd = h; sc from angles.
inline void mass_forces(const double* p, const double* x, const double* u, const double* sc,
                        double* m, double* h) {{
{mass_forces}
}}

// M and h as mass_forces does, and the partials of M qdd = h that do not depend on qdd:
// g (5 x ROW, row-major) = [dh/dq - d(M a)/dq at a = 0, dh/dqd, dh/du] in columns 0-4,
// 5-9, 10-12 (13-15 zero), and ga[15 k + 3 i + j - 2] = -d M[i][k] / dq_j (j = 2, 3, 4:
// the angles), the coefficient of a_k in d(M a)/dq. sc from angles.
inline void mass_forces_partials(const double* p, const double* x, const double* u,
                                 const double* sc, double* m, double* h, double* g,
                                 double* ga) {{
{partials}
}}

// In place: the lower triangle of the row-major 5x5 m becomes L with M = L L^T; inv_d
// gets 1 / diag(L), so that the solves multiply instead of divide.
inline void cholesky(double* m, double* inv_d) {{
  for (int j = 0; j < 5; ++j) {{
    double d = m[5 * j + j];
    for (int k = 0; k < j; ++k) d -= m[5 * j + k] * m[5 * j + k];
    d = std::sqrt(d);
    m[5 * j + j] = d;
    inv_d[j] = 1.0 / d;
    for (int i = j + 1; i < 5; ++i) {{
      double s = m[5 * i + j];
      for (int k = 0; k < j; ++k) s -= m[5 * i + k] * m[5 * j + k];
      m[5 * i + j] = s * inv_d[j];
    }}
  }}
}}

// In place: b becomes M^-1 b, given L and inv_d from cholesky.
inline void solve(const double* l, const double* inv_d, double* b) {{
  for (int i = 0; i < 5; ++i) {{
    for (int k = 0; k < i; ++k) b[i] -= l[5 * i + k] * b[k];
    b[i] *= inv_d[i];
  }}
  for (int i = 4; i >= 0; --i) {{
    for (int k = i + 1; k < 5; ++k) b[i] -= l[5 * k + i] * b[k];
    b[i] *= inv_d[i];
  }}
}}

constexpr int ROW = {row};

// In place: the 5 x ROW row-major g becomes M^-1 g, all columns at once (they vectorize).
inline void solve_rows(const double* l, const double* inv_d, double (&g)[5][ROW]) {{
  for (int i = 0; i < 5; ++i) {{
    for (int k = 0; k < i; ++k) {{
      const double lik = l[5 * i + k];
      for (int c = 0; c < ROW; ++c) g[i][c] -= lik * g[k][c];
    }}
    for (int c = 0; c < ROW; ++c) g[i][c] *= inv_d[i];
  }}
  for (int i = 4; i >= 0; --i) {{
    for (int k = i + 1; k < 5; ++k) {{
      const double lki = l[5 * k + i];
      for (int c = 0; c < ROW; ++c) g[i][c] -= lki * g[k][c];
    }}
    for (int c = 0; c < ROW; ++c) g[i][c] *= inv_d[i];
  }}
}}

}}  // namespace detail

// Continuous-time dynamics: xdot (NX) at state x (NX), input u (NU), parameters p (NP).
inline void flow(const double* p, const double* x, const double* u, double* xdot) {{
  double sc[6], m[25], h[5], inv_d[5];
  detail::angles(x, sc);
  detail::mass_forces(p, x, u, sc, m, h);
  detail::cholesky(m, inv_d);
  detail::solve(m, inv_d, h);
  for (int i = 0; i < 5; ++i) {{
    xdot[i] = x[5 + i];
    xdot[5 + i] = h[i];
  }}
}}

// flow and its Jacobians A = df/dx (NX x NX) and B = df/du (NX x NU), column-major.
inline void flow_jacobian(const double* p, const double* x, const double* u, double* xdot,
                          double* A, double* B) {{
  using detail::ROW;
  double sc[6], m[25], a[5], inv_d[5], ga[75];
  alignas(32) double g[5][ROW];
  detail::angles(x, sc);
  detail::mass_forces_partials(p, x, u, sc, m, a, &g[0][0], ga);
  detail::cholesky(m, inv_d);
  detail::solve(m, inv_d, a);
  // d qdd/dq's right-hand side at a = qdd: add the terms in a.
  for (int k = 0; k < 5; ++k)
    for (int i = 0; i < 5; ++i)
      for (int j = 2; j < 5; ++j) g[i][j] += a[k] * ga[15 * k + 3 * i + j - 2];
  detail::solve_rows(m, inv_d, g);
  for (int i = 0; i < NX * NX; ++i) A[i] = 0.0;
  for (int i = 0; i < NX * NU; ++i) B[i] = 0.0;
  for (int i = 0; i < 5; ++i) {{
    xdot[i] = x[5 + i];
    xdot[5 + i] = a[i];
    A[i + NX * (5 + i)] = 1.0;  // d q/dt = qd
    for (int j = 0; j < NX; ++j) A[5 + i + NX * j] = g[i][j];
    for (int j = 0; j < NU; ++j) B[5 + i + NX * j] = g[i][NX + j];
  }}
}}

// A = df/dx (NX x NX) and B = df/du (NX x NU), column-major.
inline void jacobian(const double* p, const double* x, const double* u, double* A, double* B) {{
  double xdot[NX];
  flow_jacobian(p, x, u, xdot, A, B);
}}

}}  // namespace nocgym::ballbot
"""


def main(argv: list[str] | None = None) -> int:
    """Writes the header (or, with ``--check``, fails if the committed one differs)."""
    args = sys.argv[1:] if argv is None else argv
    text = generate_header()
    if "--check" in args:
        same = HEADER_PATH.exists() and HEADER_PATH.read_text() == text
        print(f"{HEADER_PATH}: {'up to date' if same else 'differs from a fresh generation'}")
        return 0 if same else 1
    HEADER_PATH.write_text(text)
    print(f"wrote {HEADER_PATH} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
