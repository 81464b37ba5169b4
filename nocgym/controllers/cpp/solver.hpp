// SLQ/iLQR (single shooting) and GNMS (Gauss-Newton multiple shooting) on one discretized
// optimal control problem, the Riccati backward sweep they share, and the DARE.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "model.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nocgym {

enum class Integrator { Euler, RK4, SymplecticEuler, Discrete };

// Seconds per phase. With threads > 1 the backward sweep overlaps the sensitivities: then
// `backward` is the time the sweeping thread spent sweeping and `sensitivities` the rest of
// the joint pass, so that the two still add up to its wall time; and iLQR's first
// rollout has the other threads linearize the nodes it has passed, which counts in
// `rollout`.
struct Timing {
  double rollout = 0, sensitivities = 0, backward = 0, line_search = 0, feedback = 0;
};

struct SolveInfo {
  int iterations = 0;
  int line_search_steps = 0;
  bool converged = false;
  double cost = 0, initial_cost = 0, feedforward_increment = 0, defect = 0;
  double constraint_violation = 0, soft_gain = 0, alpha = 0;
  std::string status = "not run";
  Timing time;
  std::vector<double> cost_history;
};

inline double wrap_angle(double a) {
  return a - 2 * M_PI * std::floor((a + M_PI) / (2 * M_PI));
}

// P of x+ = A x + B u with stage cost x'Qx + u'Ru, by the structure-preserving doubling
// algorithm (quadratic convergence, no eigen-decomposition).
inline MatrixXd dare(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                     int max_iterations = 100, double tolerance = 1e-12) {
  const int n = (int)A.rows();
  if (A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n || R.rows() != B.cols() ||
      R.cols() != B.cols())
    throw std::invalid_argument("dare: A n x n, B n x m, Q n x n and R m x m expected");
  Eigen::LLT<MatrixXd> rllt(R);
  if (rllt.info() != Eigen::Success) throw std::invalid_argument("dare: R must be positive definite");
  MatrixXd Ak = A, G = B * rllt.solve(B.transpose()), H = Q;
  const MatrixXd I = MatrixXd::Identity(n, n);
  for (int i = 0; i < max_iterations; ++i) {
    Eigen::PartialPivLU<MatrixXd> W(I + G * H);
    const MatrixXd WA = W.solve(Ak), WG = W.solve(G);
    const MatrixXd Hn = H + Ak.transpose() * H * WA;
    G = G + Ak * WG * Ak.transpose();
    Ak = Ak * WA;
    const double change = (Hn - H).norm();
    H = 0.5 * (Hn + Hn.transpose());
    // A diverging H can stay finite while its norm overflows: inf <= tol * inf would
    // accept it as converged.
    const double size = H.norm();
    if (!H.allFinite() || !std::isfinite(change) || !std::isfinite(size)) break;
    if (change <= tolerance * std::max(1.0, size)) return H;
  }
  throw std::runtime_error("dare: no stabilizing solution (is (A, B) stabilizable?)");
}

// The inverse of a small symmetric positive definite matrix by Cholesky, in plain loops;
// false if it is not positive definite. Eigen's LLT solve with a matrix right-hand side
// takes its blocked triangular-solve path even at 6 x 6.
template <int N>
bool spd_inverse(const Eigen::Matrix<double, N, N>& S, Eigen::Matrix<double, N, N>& inv) {
  using Mat = Eigen::Matrix<double, N, N>;
  const int n = (int)S.rows();
  Mat L = Mat::Zero(n, n), Linv = Mat::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    double d = S(j, j);
    for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0)) return false;  // also NaN
    L(j, j) = std::sqrt(d);
    const double r = 1.0 / L(j, j);
    for (int i = j + 1; i < n; ++i) {
      double s = S(i, j);
      for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
      L(i, j) = s * r;
    }
  }
  for (int j = 0; j < n; ++j) {  // L Linv = I, column by column
    Linv(j, j) = 1.0 / L(j, j);
    for (int i = j + 1; i < n; ++i) {
      double s = 0;
      for (int k = j; k < i; ++k) s -= L(i, k) * Linv(k, j);
      Linv(i, j) = s / L(i, i);
    }
  }
  inv.noalias() = Linv.transpose() * Linv;
  return true;
}

template <int NX, int NU>
class Solver {
 public:
  using M = Model<NX, NU>;
  using X = typename M::X;
  using U = typename M::U;
  using MatA = typename M::MatA;
  using MatB = typename M::MatB;
  using MatK = Eigen::Matrix<double, NU, NX>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  struct Waypoint {
    X x;
    MatA W;
    double t, rho;
  };

  // -- problem ---------------------------------------------------------------------------
  std::shared_ptr<const M> model;
  int nx, nu, N;
  double dt;
  Integrator integrator;
  int substeps;
  // cost: dt * (e'Qe + v'Rv)/2 + waypoints per node, e'He/2 at the end, soft bounds
  MatA Q, H;
  MatUU R;
  std::vector<X> x_ref;
  std::vector<U> u_ref;
  X angle;  // 1 where the state is an angle: its error is wrapped to [-pi, pi)
  std::vector<Waypoint> waypoints;
  X x_lo, x_hi, x_w;
  U u_lo, u_hi, u_w;
  U clamp_lo, clamp_hi;
  double soft_initial = 1.0, soft_growth = 3.0, soft_max = 1e8, soft_gain = 1.0;
  // -- options ---------------------------------------------------------------------------
  int max_iterations = 5;
  double tolerance = 1e-3;  // converged when max |feedforward increment| is below
  int max_line_search = 10;
  int threads = 1;  // for the sensitivities and the cost quadratization
  // Sensitivities of a node from one linearization, at its middle substep, carried over
  // all its substeps (a^S, sum a^i b), instead of one per substep: the node's step itself
  // stays exact, its derivative is an approximation.
  bool node_linearization = false;
  double alpha_decay = 2.0;
  double merit_defect_weight = 1e3;
  // -- solution: u = us[k] + K[k] (x - xs[k]) --------------------------------------------
  std::vector<X> xs;
  std::vector<U> us;
  std::vector<MatK> K;
  std::vector<U> l;
  SolveInfo info;

  Solver(std::shared_ptr<const M> m, int horizon, double node_dt, Integrator integ, int sub)
      : model(std::move(m)), nx(model->nx()), nu(model->nu()), N(horizon), dt(node_dt),
        integrator(integ), substeps(sub) {
    if (N < 1) throw std::invalid_argument("horizon must be at least one node");
    if (!(dt > 0)) throw std::invalid_argument("node time step must be > 0");
    if (substeps < 1) throw std::invalid_argument("substeps must be >= 1");
    if (model->discrete() != (integ == Integrator::Discrete))
      throw std::invalid_argument(model->discrete()
                                      ? "a discrete model takes integrator 'discrete'"
                                      : "integrator 'discrete' needs a discrete model");
    if (integ == Integrator::SymplecticEuler && (model->nq() <= 0 || 2 * model->nq() != nx))
      throw std::invalid_argument(
          "symplectic Euler needs a model whose state is positions then velocities");
    Q = MatA::Zero(nx, nx);
    H = MatA::Zero(nx, nx);
    R = MatUU::Identity(nu, nu);
    x_ref.assign(N + 1, X::Zero(nx));
    u_ref.assign(N, U::Zero(nu));
    angle = X::Zero(nx);
    const double inf = std::numeric_limits<double>::infinity();
    x_lo = X::Constant(nx, -inf);
    x_hi = X::Constant(nx, inf);
    x_w = X::Zero(nx);
    u_lo = U::Constant(nu, -inf);
    u_hi = U::Constant(nu, inf);
    u_w = U::Zero(nu);
    clamp_lo = U::Constant(nu, -inf);
    clamp_hi = U::Constant(nu, inf);
    xs.assign(N + 1, X::Zero(nx));
    us.assign(N, U::Zero(nu));
    K.assign(N, MatK::Zero(nu, nx));
    l.assign(N, U::Zero(nu));
    xs_try = xs;
    us_try = us;
    A.assign(N, MatA::Zero(nx, nx));
    B.assign(N, MatB::Zero(nx, nu));
    d.assign(N, X::Zero(nx));
    dx.assign(N + 1, X::Zero(nx));
    du.assign(N, U::Zero(nu));
    qx.assign(N + 1, X::Zero(nx));
    qxx.assign(N + 1, MatA::Zero(nx, nx));
    qu.assign(N, U::Zero(nu));
    quu.assign(N, MatUU::Zero(nu, nu));
    K_new = K;
    l_new = l;
    data.push_back(model->create_data());
  }

  // -- dynamics --------------------------------------------------------------------------
  // One node step (substeps integrator steps) and, if asked, its exact sensitivities.
  void step(ModelData& md, const X& x0, const U& u, X& xn, MatA* Ad, MatB* Bd) const {
    if (integrator == Integrator::Discrete) {
      model->flow(md, x0, u, xn);
      if (Ad) model->jacobian(md, x0, u, *Ad, *Bd);
      return;
    }
    const double h = dt / substeps;
    if (substeps == 1) {  // the common case: no chaining, no products with identities
      single(md, x0, u, h, xn, Ad, Bd);
      return;
    }
    X x = x0;
    MatA a(nx, nx), t(nx, nx);
    MatB b(nx, nu), tb(nx, nu);
    if (Ad && node_linearization) {
      // The substeps' sensitivity taken at the middle one (closer to the exact chain than
      // the node's start), then raised to the node: a^S and (I + a + ... + a^(S-1)) b.
      const int mid = substeps / 2;
      for (int s = 0; s < substeps; ++s) {
        single(md, x, u, h, xn, s == mid ? &a : nullptr, s == mid ? &b : nullptr);
        x = xn;
      }
      // By doubling over the bits of S (P_k = a^k, G_k = sum_{i<k} a^i b): G_2k = G_k +
      // P_k G_k, P_2k = P_k^2, G_k+1 = b + a G_k, P_k+1 = a P_k; 4 substeps take 2+2
      // products instead of 3+3.
      *Ad = a;
      *Bd = b;
      int bit = 0;
      while ((substeps >> (bit + 1)) != 0) ++bit;
      for (--bit; bit >= 0; --bit) {
        tb.noalias() = *Ad * *Bd;
        *Bd += tb;
        t.noalias() = *Ad * *Ad;
        Ad->swap(t);
        if ((substeps >> bit) & 1) {
          tb.noalias() = a * *Bd;
          *Bd = tb + b;
          t.noalias() = a * *Ad;
          Ad->swap(t);
        }
      }
      return;
    }
    for (int s = 0; s < substeps; ++s) {
      if (Ad && s == 0) {
        single(md, x, u, h, xn, Ad, Bd);
      } else if (Ad) {
        single(md, x, u, h, xn, &a, &b);
        tb.noalias() = a * *Bd;
        *Bd = tb + b;
        t.noalias() = a * *Ad;
        Ad->swap(t);
      } else {
        single(md, x, u, h, xn, nullptr, nullptr);
      }
      x = xn;
    }
  }

  // -- cost ------------------------------------------------------------------------------
  double waypoint_weight(const Waypoint& w, double t) const {
    const double z = t - w.t;
    return std::sqrt(w.rho / (2 * M_PI)) * std::exp(-0.5 * w.rho * z * z);
  }
  X state_error(const X& x, const X& ref) const {
    X e = x - ref;
    for (int i = 0; i < nx; ++i)
      if (angle[i] != 0) e[i] = wrap_angle(e[i]);
    return e;
  }
  // Squared-hinge violation cost of a box (gain applied by the caller).
  template <class V>
  static double box_cost(const V& v, const V& lo, const V& hi, const V& w) {
    double c = 0;
    for (int i = 0; i < v.size(); ++i) {
      if (w[i] == 0) continue;
      const double e = v[i] > hi[i] ? v[i] - hi[i] : (v[i] < lo[i] ? v[i] - lo[i] : 0.0);
      c += 0.5 * w[i] * e * e;
    }
    return c;
  }
  template <class V>
  static double box_violation(const V& v, const V& lo, const V& hi, const V& w) {
    double c = 0;
    for (int i = 0; i < v.size(); ++i)
      if (w[i] != 0) c = std::max({c, v[i] - hi[i], lo[i] - v[i]});
    return c;
  }
  double stage_cost(int k, const X& x, const U& u) const {
    const X e = state_error(x, x_ref[k]);
    const U v = u - u_ref[k];
    double c = 0.5 * (e.dot(Q * e) + v.dot(R * v));
    c += waypoint_cost(k, x);
    c += soft_gain * (box_cost(x, x_lo, x_hi, x_w) + box_cost(u, u_lo, u_hi, u_w));
    return dt * c;
  }
  double waypoint_cost(int k, const X& x) const {
    double c = 0;
    for (const auto& w : waypoints) {
      const X e = state_error(x, w.x);
      c += 0.5 * waypoint_weight(w, k * dt) * e.dot(w.W * e);
    }
    return c;
  }
  double terminal_cost(const X& x) const {
    const X e = state_error(x, x_ref[N]);
    return 0.5 * e.dot(H * e) + dt * (waypoint_cost(N, x) + soft_gain * box_cost(x, x_lo, x_hi, x_w));
  }
  double trajectory_cost(const std::vector<X>& xt, const std::vector<U>& ut) const {
    double c = terminal_cost(xt[N]);
    for (int k = 0; k < N; ++k) c += stage_cost(k, xt[k], ut[k]);
    return c;
  }
  double violation(const std::vector<X>& xt, const std::vector<U>& ut) const {
    double v = box_violation(xt[N], x_lo, x_hi, x_w);
    for (int k = 0; k < N; ++k)
      v = std::max({v, box_violation(xt[k], x_lo, x_hi, x_w), box_violation(ut[k], u_lo, u_hi, u_w)});
    return v;
  }

  // -- solvers ---------------------------------------------------------------------------
  // Applies the current policy from x0 (iLQR's rollout), returns the cost.
  // A diverged rollout is not kept: its inf states would turn every later rollout's
  // K (x - xs) into NaN and fail all solves after it.
  double rollout(const X& x0) {
    return keep(closed_loop(x0, xs, us, K, nullptr, 0.0, xs_try, us_try));
  }

  // The same, with the linearization behind it. The rollout is sequential, the
  // linearization is not: on more than one thread, the other threads linearize each
  // node about the new trajectory as soon as the rollout has passed it, instead of
  // waiting for its end; the nodes [0, linearized) are done when it returns a finite cost.
  double rollout_linearizing(const X& x0, int& linearized) {
    linearized = 0;
#ifdef _OPENMP
    if (threads > 1) {
      ensure_data();
      std::atomic<int> rolled{0};  // nodes whose state and input the rollout has written
      std::atomic<int> next{0};    // the next node to linearize
      std::atomic<bool> over{false};
      double c = 0;
#pragma omp parallel num_threads(threads)
      {
        const int t = omp_get_thread_num();
        if (t == 0) {
          c = closed_loop(x0, xs, us, K, nullptr, 0.0, xs_try, us_try, &rolled);
          over.store(true, std::memory_order_release);
        } else {
          X xn(nx);
          while (!over.load(std::memory_order_acquire)) {
            int k = next.load(std::memory_order_relaxed);
            if (k >= rolled.load(std::memory_order_acquire)) continue;  // ahead: wait
            if (next.compare_exchange_weak(k, k + 1, std::memory_order_relaxed))
              linearize_node(*data[t], k, false, xs_try, us_try, xn);
          }
        }
      }
      linearized = std::isfinite(c) ? std::min(next.load(), N) : 0;
      return keep(c);
    }
#endif
    return rollout(x0);
  }

  // One model data per thread that evaluates the model.
  void ensure_data() {
    while ((int)data.size() < threads) data.push_back(model->create_data());
  }

  // A finite rollout's trajectory (xs_try, us_try) becomes the solver's.
  double keep(double c) {
    if (std::isfinite(c)) {
      std::swap(xs, xs_try);
      std::swap(us, us_try);
    }
    return c;
  }

  // SLQ / iLQR (thesis Algorithms 1 and 4) from the current policy.
  const SolveInfo& solve_ilqr(const X& x0) {
    check_state(x0);
    info = SolveInfo();
    soft_gain = soft_initial;
    auto t0 = now();
    int linearized = 0;  // nodes the rollout's helper threads linearized
    double J = rollout_linearizing(x0, linearized);
    info.time.rollout += since(t0);
    info.initial_cost = J;
    info.cost_history.push_back(J);
    if (!std::isfinite(J)) {
      info.cost = J;  // not the 0 of an unset cost
      return fail("the rollout of the initial policy diverged");
    }
    for (int it = 0; it < max_iterations; ++it) {
      info.iterations = it + 1;
      if (!linearize_and_sweep(false, it == 0 ? linearized : 0))
        return fail("the backward sweep failed (cost not convex)");
      info.feedforward_increment = max_abs(l_new);
      if (info.feedforward_increment < tolerance) {
        // Converged: the step would not change the plan; keep the new gains and skip
        // a line search that rounding could turn into ten rejected rollouts.
        K.swap(K_new);
        info.converged = true;
        info.cost_history.push_back(J);
        break;
      }
      const bool accepted = line_search(J, [&](double alpha) {
        return closed_loop(x0, xs, us, K_new, &l_new, alpha, xs_try, us_try);
      });
      K.swap(K_new);
      info.cost_history.push_back(J);
      if (!accepted) break;  // no descent along the LQ step: a local minimum or a bad model
      if (grow_soft_gain()) J = trajectory_cost(xs, us);
    }
    return finish(J, "ilqr");
  }

  // GNMS preparation phase: sensitivities and defects at (xs, us), backward sweep.
  bool prepare() { return linearize_and_sweep(true); }

  // GNMS feedback phase: the full Gauss-Newton step from the measured x0 (alpha = 1).
  void feedback(const X& x0) {
    auto t0 = now();
    apply_step(x0, 1.0, xs_try, us_try);
    std::swap(xs, xs_try);
    std::swap(us, us_try);
    K = K_new;
    l = l_new;
    info.time.feedback += since(t0);
  }

  // One real-time iteration (Algorithm 5): the feedback phase from x0 on the prepared
  // linearization (prepared here if it is not). Call prepare() afterwards, off the
  // critical path, for the next one.
  const SolveInfo& rti(const X& x0) {
    check_state(x0);
    info = SolveInfo();
    if (!prepared) {
      soft_gain = soft_initial;
      if (!prepare()) return fail("the backward sweep failed (cost not convex)");
    }
    info.defect = max_abs(d);
    feedback(x0);
    prepared = false;
    info.iterations = 1;
    info.converged = true;
    info.feedforward_increment = max_abs(l_new);
    return finish(trajectory_cost(xs, us), "gnms-rti");
  }

  // The preparation phase timed on its own (the part of an RTI off the critical path).
  double prepare_timed() {
    auto t0 = now();
    prepared = prepare();
    if (!prepared) throw std::runtime_error("the backward sweep failed (cost not convex)");
    return since(t0);
  }

  // GNMS to convergence: Gauss-Newton steps with a merit line search on cost + defects.
  const SolveInfo& solve_gnms(const X& x0) {
    check_state(x0);
    info = SolveInfo();
    soft_gain = soft_initial;
    xs[0] = x0;
    double merit = 0;
    for (int it = 0; it < max_iterations; ++it) {
      info.iterations = it + 1;
      if (!prepare()) return fail("the backward sweep failed (cost not convex)");
      merit = trajectory_cost(xs, us) + merit_defect_weight * sum_abs(d);
      if (it == 0) {
        info.initial_cost = trajectory_cost(xs, us);
        info.cost_history.push_back(info.initial_cost);
      }
      info.feedforward_increment = max_abs(l_new);
      const bool accepted = line_search(merit, [&](double alpha) {
        apply_step(x0, alpha, xs_try, us_try);
        return merit_of(xs_try, us_try);
      });
      K = K_new;
      l = l_new;
      info.cost_history.push_back(trajectory_cost(xs, us));
      if (info.feedforward_increment < tolerance && defect_now() < 1e-6) {
        info.converged = true;
        break;
      }
      if (!accepted) break;
      grow_soft_gain();  // the next prepare() costs the iterate with it
    }
    prepared = false;
    info.defect = defect_now();
    return finish(trajectory_cost(xs, us), "gnms");
  }

  // Moves the solution n nodes ahead (MPC warm start); the tail repeats the last node.
  void shift(int n) {
    if (n <= 0) return;
    n = std::min(n, N);
    // The last node's input and gain, taken before rotating: for n == N no rotated
    // index holds them (the tail took node 0's before).
    const U u_last = us[N - 1];
    const MatK K_last = K[N - 1];
    std::rotate(xs.begin(), xs.begin() + n, xs.end());
    std::rotate(us.begin(), us.begin() + n, us.end());
    std::rotate(K.begin(), K.begin() + n, K.end());
    std::rotate(l.begin(), l.begin() + n, l.end());
    for (int k = N - n; k < N; ++k) {
      us[k] = u_last;
      K[k] = K_last;
      l[k].setZero();
    }
    for (int k = N + 1 - n; k <= N; ++k) xs[k] = xs[N - n];
    prepared = false;
  }

  // The current policy's input at node k for state x, clamped.
  U policy(int k, const X& x) const {
    k = std::clamp(k, 0, N - 1);
    return clamp(us[k] + K[k] * (x - xs[k]));
  }

  // x after running the current policy for `duration` seconds from x0 (policy-lag
  // prediction); the last partial node is integrated with a shorter step.
  X predict(const X& x0, double duration) const {
    // Data of its own: Python may call this while a solve (GIL released) uses the solver's.
    const auto md = model->create_data();
    X x = x0, xn(nx);
    double t = 0;
    int k = 0;
    while (t < duration - 1e-12) {
      const double h = std::min(dt, duration - t);
      const U u = policy(k, x);
      if (integrator == Integrator::Discrete) {
        model->flow(*md, x, u, xn);
      } else {
        const int sub = std::max(1, (int)std::ceil(substeps * h / dt - 1e-9));
        X y = x;
        for (int s = 0; s < sub; ++s) {
          single(*md, y, u, h / sub, xn, nullptr, nullptr);
          y = xn;
        }
      }
      x = xn;
      t += h;
      ++k;
    }
    return x;
  }

  // LQR about (x, u) on the node step: the gain K (u = u + K (x' - x)) and P of the DARE
  // with the stage weights dt*Q and dt*R.
  std::pair<MatrixXd, MatrixXd> lqr(const X& x, const U& u, const MatrixXd& Qw,
                                    const MatrixXd& Rw) const {
    X xn(nx);
    MatA a(nx, nx);
    MatB b(nx, nu);
    const auto md = model->create_data();  // as predict's
    step(*md, x, u, xn, &a, &b);
    const MatrixXd P = dare(a, b, dt * Qw, dt * Rw);
    const MatrixXd bp = MatrixXd(b).transpose() * P;
    const MatrixXd Kl = -(dt * Rw + bp * MatrixXd(b)).ldlt().solve(bp * MatrixXd(a));
    return {Kl, P};
  }

  bool prepared = false;
  std::vector<MatA> A;
  std::vector<MatB> B;
  std::vector<X> d;  // defects f(xs[k], us[k]) - xs[k+1]

 private:
  // The model's data, one per thread of linearize(); data[0] also for the serial passes.
  std::vector<std::unique_ptr<ModelData>> data;
  std::vector<X> xs_try, dx, qx;
  std::vector<U> us_try, du, qu;
  std::vector<MatA> qxx;
  std::vector<MatUU> quu;
  std::vector<MatK> K_new;
  std::vector<U> l_new;

  static std::chrono::steady_clock::time_point now() { return std::chrono::steady_clock::now(); }
  static double since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  bool has_soft() const { return x_w.any() || u_w.any(); }
  // Paper III: gamma_i = gamma_0^i, up to soft_max; false if the gain stays.
  bool grow_soft_gain() {
    if (!(soft_gain < soft_max && has_soft())) return false;
    soft_gain = std::min(soft_max, soft_gain * soft_growth);
    return true;
  }
  // Backtracking from alpha = 1: trial(alpha) fills (xs_try, us_try) and returns its value
  // (cost or merit); the first finite one below `value` replaces (xs, us) and `value`.
  template <class Trial>
  bool line_search(double& value, Trial&& trial) {
    const auto t0 = now();
    double alpha = 1.0;
    bool accepted = false;
    for (int ls = 0; ls < max_line_search; ++ls, alpha /= alpha_decay) {
      info.line_search_steps++;
      const double v = trial(alpha);
      if (std::isfinite(v) && v < value) {
        std::swap(xs, xs_try);
        std::swap(us, us_try);
        value = v;
        accepted = true;
        break;
      }
    }
    info.time.line_search += since(t0);
    info.alpha = accepted ? alpha : 0.0;
    return accepted;
  }
  void check_state(const X& x0) const {
    if (!x0.allFinite()) throw std::invalid_argument("initial state has NaN or inf entries");
  }
  const SolveInfo& fail(const std::string& why) {
    info.status = why;
    info.converged = false;
    return info;
  }
  const SolveInfo& finish(double J, const char* method) {
    info.cost = J;
    info.soft_gain = soft_gain;
    info.constraint_violation = violation(xs, us);
    bool finite = std::isfinite(J);
    for (int k = 0; k < N && finite; ++k) finite = us[k].allFinite() && K[k].allFinite();
    info.status = finite ? std::string("ok (") + method + ")" : "the solution is not finite";
    if (!finite) info.converged = false;
    return info;
  }
  U clamp(const U& u) const { return u.cwiseMax(clamp_lo).cwiseMin(clamp_hi); }
  template <class V>
  static double max_abs(const std::vector<V>& v) {
    double m = 0;
    for (const auto& e : v) m = std::max(m, e.cwiseAbs().maxCoeff());
    return m;
  }
  template <class V>
  static double sum_abs(const std::vector<V>& v) {
    double m = 0;
    for (const auto& e : v) m += e.cwiseAbs().sum();
    return m;
  }
  double defect_now() {
    X xn(nx);
    double m = 0;
    for (int k = 0; k < N; ++k) {
      step(*data[0], xs[k], us[k], xn, nullptr, nullptr);
      m = std::max(m, (xn - xs[k + 1]).cwiseAbs().maxCoeff());
    }
    return m;
  }
  double merit_of(const std::vector<X>& xt, const std::vector<U>& ut) {
    X xn(nx);
    double defects = 0;
    for (int k = 0; k < N; ++k) {
      step(*data[0], xt[k], ut[k], xn, nullptr, nullptr);
      defects += (xn - xt[k + 1]).cwiseAbs().sum();
    }
    return trajectory_cost(xt, ut) + merit_defect_weight * defects;
  }

  // One integrator step of length h.
  void single(ModelData& md, const X& x, const U& u, double h, X& xn, MatA* a, MatB* b) const {
    X f(nx);
    switch (integrator) {
      case Integrator::Euler: {
        model->flow(md, x, u, f);
        xn = x + h * f;
        if (a) {
          model->jacobian(md, x, u, *a, *b);
          *a = MatA::Identity(nx, nx) + h * *a;
          *b *= h;
        }
        return;
      }
      case Integrator::RK4: {
        X k1(nx), k2(nx), k3(nx), k4(nx);
        model->flow(md, x, u, k1);
        const X x2 = x + 0.5 * h * k1;
        model->flow(md, x2, u, k2);
        const X x3 = x + 0.5 * h * k2;
        model->flow(md, x3, u, k3);
        const X x4 = x + h * k3;
        model->flow(md, x4, u, k4);
        xn = x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
        if (a) {
          // Chain rule through the stages: dk_i = J_i (I + c_i h dk_{i-1}) etc.
          MatA fx(nx, nx), s2(nx, nx), s3(nx, nx), s4(nx, nx);
          MatB fu(nx, nu), t2(nx, nu), t3(nx, nu), t4(nx, nu);
          model->jacobian(md, x, u, fx, fu);
          const MatA s1 = fx;
          const MatB t1 = fu;
          model->jacobian(md, x2, u, fx, fu);
          s2.noalias() = fx + 0.5 * h * fx * s1;
          t2.noalias() = fu + 0.5 * h * fx * t1;
          model->jacobian(md, x3, u, fx, fu);
          s3.noalias() = fx + 0.5 * h * fx * s2;
          t3.noalias() = fu + 0.5 * h * fx * t2;
          model->jacobian(md, x4, u, fx, fu);
          s4.noalias() = fx + h * fx * s3;
          t4.noalias() = fu + h * fx * t3;
          *a = MatA::Identity(nx, nx) + (h / 6) * (s1 + 2 * s2 + 2 * s3 + s4);
          *b = (h / 6) * (t1 + 2 * t2 + 2 * t3 + t4);
        }
        return;
      }
      case Integrator::SymplecticEuler: {
        // v+ = v + h f_v(q, v, u), then q+ = q + h f_q(q, v+).
        const int nq = model->nq(), nv = nx - nq;
        X y = x, g(nx);
        if (!a) {
          model->flow(md, x, u, f);
          y.tail(nv) += h * f.tail(nv);
          model->position_rate(md, y, u, g, nullptr, nullptr);
          xn = y;
          xn.head(nq) += h * g.head(nq);
          return;
        }
        MatA fx(nx, nx), gx(nx, nx);
        MatB fu(nx, nu), gu(nx, nu);
        model->flow_jacobian(md, x, u, f, fx, fu);
        y.tail(nv) += h * f.tail(nv);
        model->position_rate(md, y, u, g, &gx, &gu);
        xn = y;
        xn.head(nq) += h * g.head(nq);
        // Rows of y = (q, v+): dy/dx = I + h [0; f_v,x], dy/du = h [0; f_v,u].
        a->setIdentity();
        a->bottomRows(nv) += h * fx.bottomRows(nv);
        b->setZero();
        b->bottomRows(nv) = h * fu.bottomRows(nv);
        // q+ rows: [I 0] + h g_q,x dy/dx, where only g_q's velocity columns meet the
        // non-identity rows of dy/dx.
        a->topRows(nq) += h * gx.topRows(nq);
        a->topRows(nq).noalias() += (h * h) * gx.topRightCorner(nq, nv) * fx.bottomRows(nv);
        b->topRows(nq) = h * gu.topRows(nq);
        b->topRows(nq).noalias() += (h * h) * gx.topRightCorner(nq, nv) * fu.bottomRows(nv);
        return;
      }
      case Integrator::Discrete:
        break;
    }
    throw std::logic_error("unknown integrator");
  }

  // Rollout of u = us[k] + alpha l[k] + K[k] (x - xs[k]) from x0 into (xt, ut).
  // ``rolled`` (if given) is told each node k whose xt[k] and ut[k] are written: k + 1.
  double closed_loop(const X& x0, const std::vector<X>& xn, const std::vector<U>& un,
                     const std::vector<MatK>& Kp, const std::vector<U>* lp, double alpha,
                     std::vector<X>& xt, std::vector<U>& ut,
                     std::atomic<int>* rolled = nullptr) {
    xt[0] = x0;
    double c = 0;
    for (int k = 0; k < N; ++k) {
      U u = un[k] + Kp[k] * (xt[k] - xn[k]);
      if (lp) u += alpha * (*lp)[k];
      ut[k] = clamp(u);
      if (rolled) rolled->store(k + 1, std::memory_order_release);
      step(*data[0], xt[k], ut[k], xt[k + 1], nullptr, nullptr);
      if (!xt[k + 1].allFinite()) return std::numeric_limits<double>::infinity();
      c += stage_cost(k, xt[k], ut[k]);
    }
    return c + terminal_cost(xt[N]);
  }

  // Linear model xs[k+1] + dx[k+1] = f(xs[k], us[k]) + A dx + B du (with defects for GNMS)
  // and the quadratic cost model along (xs, us).
  void linearize_node(ModelData& md, int k, bool defects, X& xn) {
    linearize_node(md, k, defects, xs, us, xn);
  }
  // The same about the trajectory (xt, ut): the rollout's, while it is being written.
  void linearize_node(ModelData& md, int k, bool defects, const std::vector<X>& xt,
                      const std::vector<U>& ut, X& xn) {
    step(md, xt[k], ut[k], xn, &A[k], &B[k]);
    if (defects)
      d[k] = xn - xt[k + 1];
    else
      d[k].setZero();
    quadratize(k, xt[k], &ut[k]);
  }

  // The linearization and the backward sweep on it, with their times. On one thread, one
  // after the other. On more (the thesis's parallel sensitivities), they overlap: the
  // threads take the nodes from the last one down, and thread 0 sweeps each node as soon
  // as it is in, taking a node to linearize whenever the next one is not. Every node's
  // numbers are computed as in the serial passes, so that the result does not depend on
  // the schedule. The nodes [0, first) are linearized already (by the rollout's helpers).
  // False if the sweep failed.
  bool linearize_and_sweep(bool defects, int first = 0) {
    ensure_data();
    auto t0 = now();
    quadratize(N, xs[N], nullptr);
    Sweep sweep(*this, defects);
    bool ok = true;
#ifdef _OPENMP
    if (threads > 1) {
      std::unique_ptr<std::atomic<bool>[]> ready(new std::atomic<bool>[N]);
      for (int k = 0; k < N; ++k) ready[k].store(k < first, std::memory_order_relaxed);
      std::atomic<int> next{N - 1};
      std::atomic<bool> stop{false};
      double swept = 0;
#pragma omp parallel num_threads(threads)
      {
        const int t = omp_get_thread_num();
        X xn(nx);
        auto take = [&]() {
          const int k = next.fetch_sub(1, std::memory_order_relaxed);
          if (k < first) return false;
          linearize_node(*data[t], k, defects, xn);
          ready[k].store(true, std::memory_order_release);
          return true;
        };
        if (t == 0) {
          for (int k = N - 1; k >= 0;) {
            if (ready[k].load(std::memory_order_acquire)) {
              const auto ts = now();
              const bool done = sweep.at(k--);
              swept += since(ts);
              if (!done) {
                ok = false;
                stop.store(true, std::memory_order_relaxed);
                break;
              }
            } else {
              take();  // or wait: another thread has node k in hand
            }
          }
        } else {
          while (!stop.load(std::memory_order_relaxed) && take()) {
          }
        }
      }
      info.time.backward += swept;
      info.time.sensitivities += since(t0) - swept;
      return ok;
    }
#endif
    X xn(nx);
    for (int k = first; k < N; ++k) linearize_node(*data[0], k, defects, xn);
    info.time.sensitivities += since(t0);
    t0 = now();
    for (int k = N - 1; k >= 0 && ok; --k) ok = sweep.at(k);
    info.time.backward += since(t0);
    return ok;
  }

  void quadratize(int k, const X& x, const U* u) {
    const double w = (k < N) ? dt : 1.0;
    const X e = state_error(x, x_ref[k]);
    const MatA& Qk = (k < N) ? Q : H;
    qxx[k] = w * Qk;
    qx[k] = w * (Qk * e);
    for (const auto& wp : waypoints) {
      const double g = dt * waypoint_weight(wp, k * dt);
      qxx[k] += g * wp.W;
      qx[k] += g * (wp.W * state_error(x, wp.x));
    }
    add_box(x, x_lo, x_hi, x_w, dt * soft_gain, qx[k], qxx[k]);
    if (u) {
      const U v = *u - u_ref[k];
      quu[k] = dt * R;
      qu[k] = dt * (R * v);
      add_box(*u, u_lo, u_hi, u_w, dt * soft_gain, qu[k], quu[k]);
    }
  }
  template <class V, class Mat>
  static void add_box(const V& v, const V& lo, const V& hi, const V& w, double g, V& grad,
                      Mat& hess) {
    for (int i = 0; i < v.size(); ++i) {
      if (w[i] == 0) continue;
      const double e = v[i] > hi[i] ? v[i] - hi[i] : (v[i] < lo[i] ? v[i] - lo[i] : 0.0);
      if (e != 0) {
        grad[i] += g * w[i] * e;
        hess(i, i) += g * w[i];
      }
    }
  }

  // Riccati backward sweep of the LQ subproblem, one node at a time from N - 1 down (after
  // quadratize(N)); with defects for multiple shooting. Holds the value function.
  struct Sweep {
    Solver& s;
    bool defects;
    MatA P, PA, Qxx;
    X p, pd, Qx;
    MatB PB;
    MatUU Quu, Hinv;
    MatK Qux;
    U Qu;
    Sweep(Solver& solver, bool with_defects)
        : s(solver), defects(with_defects), P(s.qxx[s.N]), PA(s.nx, s.nx), Qxx(s.nx, s.nx),
          p(s.qx[s.N]), pd(s.nx), Qx(s.nx), PB(s.nx, s.nu), Quu(s.nu, s.nu), Hinv(s.nu, s.nu),
          Qux(s.nu, s.nx), Qu(s.nu) {}
    // False if node k's Quu is not positive definite.
    bool at(int k) {
      const MatA& A = s.A[k];
      const MatB& B = s.B[k];
      PA.noalias() = P * A;
      PB.noalias() = P * B;
      pd = p;
      if (defects) pd.noalias() += P * s.d[k];
      Qxx = s.qxx[k];
      Qxx.noalias() += A.transpose() * PA;
      Quu = s.quu[k];
      Quu.noalias() += B.transpose() * PB;
      Qux.noalias() = B.transpose() * PA;
      Qx = s.qx[k];
      Qx.noalias() += A.transpose() * pd;
      Qu = s.qu[k];
      Qu.noalias() += B.transpose() * pd;
      // The inverse of the small SPD Quu, then products: cheaper than triangular solves
      // with a 12-column right-hand side, which take Eigen's blocked path.
      if (!spd_inverse<NU>(Quu, Hinv)) return false;
      s.K_new[k].noalias() = -Hinv * Qux;
      s.l_new[k].noalias() = -Hinv * Qu;
      P = Qxx;
      P.noalias() += Qux.transpose() * s.K_new[k];
      P = 0.5 * (P + P.transpose()).eval();
      p = Qx;
      p.noalias() += Qux.transpose() * s.l_new[k];
      return true;
    }
  };

  // (xs, us) + alpha (dx, du) with dx from the linear model (GNMS forward pass).
  void apply_step(const X& x0, double alpha, std::vector<X>& xt, std::vector<U>& ut) {
    dx[0] = x0 - xs[0];
    xt[0] = x0;
    for (int k = 0; k < N; ++k) {
      du[k] = l_new[k] + K_new[k] * dx[k];
      const U u = clamp(us[k] + alpha * du[k]);
      du[k] = (u - us[k]) / alpha;
      ut[k] = u;
      dx[k + 1] = A[k] * dx[k] + B[k] * du[k] + d[k];
      xt[k + 1] = xs[k + 1] + alpha * dx[k + 1];
    }
  }
};

}  // namespace nocgym
