// Dynamics models for the optimal control solvers: continuous flows with Jacobians.
#pragma once

#include <Eigen/Dense>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace nocgym {

using Eigen::Dynamic;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// What a model writes while it evaluates (pinocchio's Data, scratch): a model holds its
// parameters only, so that threads evaluating one model at once each bring their own data.
struct ModelData {
  virtual ~ModelData() = default;
};

// Size-erased face of a model, what Python and the size dispatch see.
struct ModelBase {
  virtual ~ModelBase() = default;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  // Positions come first in the state: symplectic Euler integrates x[nq:] first, then
  // x[:nq] from the new velocities. 0 = the model has no such split.
  virtual int nq() const = 0;
  // A discrete model's flow is the next state and its Jacobians are the step's.
  virtual bool discrete() const { return false; }
  virtual std::string name() const = 0;
  // A data for evaluating this model: the caller's, one per thread that evaluates it.
  virtual std::unique_ptr<ModelData> create_data() const { return std::make_unique<ModelData>(); }
  virtual VectorXd flow_dyn(ModelData& data, const VectorXd& x, const VectorXd& u) const = 0;
  virtual void jacobian_dyn(ModelData& data, const VectorXd& x, const VectorXd& u, MatrixXd& A,
                            MatrixXd& B) const = 0;
  // Seconds per Jacobian evaluation at (x, u), timed over `repeats` calls as the solvers
  // make them (fixed sizes, no conversion): for the derivative benchmark.
  virtual double time_jacobian(const VectorXd& x, const VectorXd& u, int repeats) const = 0;
  // Jacobians by central differences instead of the analytic ones (for comparison).
  bool finite_differences = false;
  double fd_step = 1e-6;
};

template <int NX, int NU>
struct Model : ModelBase {
  using X = Eigen::Matrix<double, NX, 1>;
  using U = Eigen::Matrix<double, NU, 1>;
  using MatA = Eigen::Matrix<double, NX, NX>;
  using MatB = Eigen::Matrix<double, NX, NU>;

  virtual void flow(ModelData& data, const X& x, const U& u, X& xdot) const = 0;
  virtual void analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                                 MatB& B) const = 0;

  void jacobian(ModelData& data, const X& x, const U& u, MatA& A, MatB& B) const {
    if (finite_differences) {
      fd_jacobian(data, x, u, A, B);
    } else {
      analytic_jacobian(data, x, u, A, B);
    }
  }

  // The flow and its Jacobians at one point: models whose Jacobian pass yields the flow
  // (pinocchio's ABA derivatives) override it to evaluate the dynamics once.
  virtual void flow_jacobian(ModelData& data, const X& x, const U& u, X& xdot, MatA& A,
                             MatB& B) const {
    flow(data, x, u, xdot);
    jacobian(data, x, u, A, B);
  }

  // Rows [0, nq) of the flow, the position rates (and of A and B if given): symplectic
  // Euler needs only these at its second point, which spares models the dynamics there.
  virtual void position_rate(ModelData& data, const X& x, const U& u, X& xdot, MatA* A,
                             MatB* B) const {
    flow(data, x, u, xdot);
    if (A) jacobian(data, x, u, *A, *B);
  }

  void fd_jacobian(ModelData& data, const X& x, const U& u, MatA& A, MatB& B) const {
    const int n = nx(), m = nu();
    X xp = x, fp(n), fm(n);
    U up = u;
    for (int i = 0; i < n; ++i) {
      const double h = fd_step * std::max(1.0, std::abs(x[i]));
      xp[i] = x[i] + h;
      flow(data, xp, u, fp);
      xp[i] = x[i] - h;
      flow(data, xp, u, fm);
      xp[i] = x[i];
      A.col(i) = (fp - fm) / (2 * h);
    }
    for (int i = 0; i < m; ++i) {
      const double h = fd_step * std::max(1.0, std::abs(u[i]));
      up[i] = u[i] + h;
      flow(data, x, up, fp);
      up[i] = u[i] - h;
      flow(data, x, up, fm);
      up[i] = u[i];
      B.col(i) = (fp - fm) / (2 * h);
    }
  }

  double time_jacobian(const VectorXd& x, const VectorXd& u, int repeats) const override {
    check(x, u);
    if (repeats < 1) throw std::invalid_argument("repeats must be >= 1");
    const X xf(x);
    const U uf(u);
    MatA A(nx(), nx());
    MatB B(nx(), nu());
    const auto data = create_data();
    double sink = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < repeats; ++i) {
      jacobian(*data, xf, uf, A, B);
      sink += A(0, 0);  // keeps the calls
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return sink == sink ? t / repeats : t / repeats;
  }

  VectorXd flow_dyn(ModelData& data, const VectorXd& x, const VectorXd& u) const override {
    check(x, u);
    X xd(nx());
    flow(data, X(x), U(u), xd);
    return xd;
  }
  void jacobian_dyn(ModelData& data, const VectorXd& x, const VectorXd& u, MatrixXd& A,
                    MatrixXd& B) const override {
    check(x, u);
    MatA a(nx(), nx());
    MatB b(nx(), nu());
    jacobian(data, X(x), U(u), a, b);
    A = a;
    B = b;
  }

 private:
  void check(const VectorXd& x, const VectorXd& u) const {
    if (x.size() != nx() || u.size() != nu())
      throw std::invalid_argument(name() + ": state must have " + std::to_string(nx()) +
                                  " entries and input " + std::to_string(nu()) + ", got " +
                                  std::to_string(x.size()) + " and " +
                                  std::to_string(u.size()));
  }
};

// x+ = A x + B u + c (discrete) or xdot = A x + B u + c (continuous): tests and LQ problems.
struct LinearModel : Model<Dynamic, Dynamic> {
  MatrixXd A_, B_;
  VectorXd c_;
  bool discrete_;
  int nq_;
  LinearModel(MatrixXd A, MatrixXd B, VectorXd c, bool is_discrete, int nq)
      : A_(std::move(A)), B_(std::move(B)), c_(std::move(c)), discrete_(is_discrete), nq_(nq) {
    if (A_.rows() != A_.cols() || B_.rows() != A_.rows() || c_.size() != A_.rows())
      throw std::invalid_argument("LinearModel: A must be n x n, B n x m and c of size n");
  }
  int nx() const override { return (int)A_.rows(); }
  int nu() const override { return (int)B_.cols(); }
  int nq() const override { return nq_; }
  bool discrete() const override { return discrete_; }
  std::string name() const override { return "linear"; }
  void flow(ModelData&, const X& x, const U& u, X& xdot) const override {
    xdot = A_ * x + B_ * u + c_;
  }
  void analytic_jacobian(ModelData&, const X&, const U&, MatA& A, MatB& B) const override {
    A = A_;
    B = B_;
  }
};

// The data of a model that wraps another: the inner model's own.
struct WrapperData : ModelData {
  std::unique_ptr<ModelData> inner;
  explicit WrapperData(const ModelBase& m) : inner(m.create_data()) {}
};
// The inner model's part of a wrapper's data (created by the wrapper's create_data).
inline ModelData& inner_data(ModelData& data) { return *static_cast<WrapperData&>(data).inner; }

// Adapts any model to the size-dynamic solver (for the finite-difference comparison and
// for sizes without a compiled fixed-size solver).
struct DynamicAdapter : Model<Dynamic, Dynamic> {
  std::shared_ptr<const ModelBase> inner;
  explicit DynamicAdapter(std::shared_ptr<const ModelBase> m) : inner(std::move(m)) {}
  int nx() const override { return inner->nx(); }
  int nu() const override { return inner->nu(); }
  int nq() const override { return inner->nq(); }
  bool discrete() const override { return inner->discrete(); }
  std::string name() const override { return inner->name(); }
  std::unique_ptr<ModelData> create_data() const override {
    return std::make_unique<WrapperData>(*inner);
  }
  void flow(ModelData& data, const X& x, const U& u, X& xdot) const override {
    xdot = inner->flow_dyn(inner_data(data), x, u);
  }
  void analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                         MatB& B) const override {
    MatrixXd a, b;
    inner->jacobian_dyn(inner_data(data), x, u, a, b);
    A = a;
    B = b;
  }
};

}  // namespace nocgym
