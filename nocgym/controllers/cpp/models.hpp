// The analytic models of the solvers: Firefly hexrotor (thesis eq. 3.7), one-DoF joint,
// and the generated ballbot model.
#pragma once

#include <cmath>

#include "model.hpp"

namespace nocgym {

// State [p (3, world), roll, pitch, yaw (Z-Y-X), v (3, world), w (3, body)], input the six
// rotor thrusts [N]. J w' = M - w x J w, M = allocation rows 1-3 @ f, T = row 0 @ f. The
// rotor speed lag is neglected, as in the thesis (ActuatorLagModel adds it).
struct HexrotorModel : Model<12, 6> {
  double mass, gravity;
  Eigen::Matrix3d J, Jinv;
  Eigen::Matrix<double, 4, 6> alloc;
  HexrotorModel(double m, const Eigen::Matrix3d& inertia, const Eigen::Matrix<double, 4, 6>& a,
                double g)
      : mass(m), gravity(g), J(inertia), Jinv(inertia.inverse()), alloc(a) {
    if (!(m > 0) || !(g >= 0)) throw std::invalid_argument("HexrotorModel: mass must be > 0");
  }
  int nx() const override { return 12; }
  int nu() const override { return 6; }
  int nq() const override { return 6; }
  std::string name() const override { return "hexrotor"; }

  // Sines and cosines of roll, pitch, yaw, and the Euler-rate terms: computed once per
  // evaluation and shared by the flow and its Jacobians.
  struct Trig {
    double cr, sr, cp, sp, cy, sy, tp, sec;
    explicit Trig(const X& x)
        : cr(std::cos(x[3])), sr(std::sin(x[3])), cp(std::cos(x[4])), sp(std::sin(x[4])),
          cy(std::cos(x[5])), sy(std::sin(x[5])), tp(sp / cp), sec(1.0 / cp) {}
  };

  void flow(ModelData&, const X& x, const U& u, X& xd) const override {
    flow_of(Trig(x), x, u, xd);
  }

  void analytic_jacobian(ModelData&, const X& x, const U& u, MatA& A, MatB& B) const override {
    jacobian_of(Trig(x), x, u, A, B);
  }

  void flow_jacobian(ModelData& data, const X& x, const U& u, X& xd, MatA& A,
                     MatB& B) const override {
    if (finite_differences) return Model::flow_jacobian(data, x, u, xd, A, B);
    const Trig t(x);
    flow_of(t, x, u, xd);
    jacobian_of(t, x, u, A, B);
  }

  // Rows 0-5 only (p' = v, the Euler rates W w): what symplectic Euler's second point needs.
  void position_rate(ModelData& data, const X& x, const U& u, X& xd, MatA* A,
                     MatB* B) const override {
    if (finite_differences) return Model::position_rate(data, x, u, xd, A, B);
    const Trig t(x);
    const Eigen::Vector3d w = x.segment<3>(9);
    xd.segment<3>(0) = x.segment<3>(6);
    euler_rates(t, w, xd);
    if (!A) return;
    A->topRows<6>().setZero();
    B->topRows<6>().setZero();
    A->block<3, 3>(0, 6).setIdentity();
    euler_rate_jacobian(t, w, *A);
  }

 private:
  static void euler_rates(const Trig& t, const Eigen::Vector3d& w, X& xd) {
    xd[3] = w[0] + t.sr * t.tp * w[1] + t.cr * t.tp * w[2];
    xd[4] = t.cr * w[1] - t.sr * w[2];
    xd[5] = (t.sr * w[1] + t.cr * w[2]) * t.sec;
  }
  // Rows 3-5 of A: the Euler rates W(roll, pitch) w.
  static void euler_rate_jacobian(const Trig& t, const Eigen::Vector3d& w, MatA& A) {
    const double cr = t.cr, sr = t.sr, tp = t.tp, sec = t.sec;
    A(3, 3) = cr * tp * w[1] - sr * tp * w[2];
    A(3, 4) = (sr * w[1] + cr * w[2]) * sec * sec;
    A(4, 3) = -sr * w[1] - cr * w[2];
    A(5, 3) = (cr * w[1] - sr * w[2]) * sec;
    A(5, 4) = (sr * w[1] + cr * w[2]) * t.sp * sec * sec;
    A.block<3, 3>(3, 9) << 1, sr * tp, cr * tp, 0, cr, -sr, 0, sr * sec, cr * sec;
  }

  void flow_of(const Trig& t, const X& x, const U& u, X& xd) const {
    const double cr = t.cr, sr = t.sr, cp = t.cp, sp = t.sp, cy = t.cy, sy = t.sy;
    const Eigen::Vector3d w = x.segment<3>(9);
    xd.segment<3>(0) = x.segment<3>(6);
    euler_rates(t, w, xd);
    const double a = alloc.row(0).dot(u) / mass;
    xd[6] = a * (cy * sp * cr + sy * sr);
    xd[7] = a * (sy * sp * cr - cy * sr);
    xd[8] = a * cp * cr - gravity;
    const Eigen::Vector3d moment = alloc.bottomRows<3>() * u;
    xd.segment<3>(9) = Jinv * (moment - w.cross(J * w));
  }

  void jacobian_of(const Trig& t, const X& x, const U& u, MatA& A, MatB& B) const {
    const double cr = t.cr, sr = t.sr, cp = t.cp, sp = t.sp, cy = t.cy, sy = t.sy;
    const Eigen::Vector3d w = x.segment<3>(9);
    A.setZero();
    B.setZero();
    A.block<3, 3>(0, 6).setIdentity();
    euler_rate_jacobian(t, w, A);
    // Thrust along the body z axis, R e3.
    const double a = alloc.row(0).dot(u) / mass;
    A(6, 3) = a * (-cy * sp * sr + sy * cr);
    A(7, 3) = a * (-sy * sp * sr - cy * cr);
    A(8, 3) = -a * cp * sr;
    A(6, 4) = a * cy * cp * cr;
    A(7, 4) = a * sy * cp * cr;
    A(8, 4) = -a * sp * cr;
    A(6, 5) = a * (-sy * sp * cr + cy * sr);
    A(7, 5) = a * (cy * sp * cr + sy * sr);
    const Eigen::Vector3d z(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr);
    B.block<3, 6>(6, 0) = z * alloc.row(0) / mass;
    // Euler's equation: d(w x J w)/dw = [w x] J - [J w x].
    const Eigen::Vector3d jw = J * w;
    Eigen::Matrix3d wx, jwx;
    wx << 0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0;
    jwx << 0, -jw[2], jw[1], jw[2], 0, -jw[0], -jw[1], jw[0], 0;
    A.block<3, 3>(9, 9) = -Jinv * (wx * J - jwx);
    B.block<3, 6>(9, 0) = Jinv * alloc.bottomRows<3>();
  }
};

// A mass on a linear joint pushed by a force: state [position, velocity], input force [N].
struct JointModel : Model<2, 1> {
  double mass, damping;
  JointModel(double m, double b) : mass(m), damping(b) {
    if (!(m > 0)) throw std::invalid_argument("JointModel: mass must be > 0");
  }
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int nq() const override { return 1; }
  std::string name() const override { return "joint"; }
  void flow(ModelData&, const X& x, const U& u, X& xd) const override {
    xd << x[1], (u[0] - damping * x[1]) / mass;
  }
  void analytic_jacobian(ModelData&, const X&, const U&, MatA& A, MatB& B) const override {
    A << 0, 1, 0, -damping / mass;
    B << 0, 1 / mass;
  }
};

// A model with a constant term added to its flow, xdot = f(x, u) + bias: the disturbance
// estimate of an offset-free MPC (an unmodelled force as an acceleration on the velocity
// rows). The Jacobians are the inner model's; ``bias`` may change between solves.
template <int NX, int NU>
struct BiasedModel : Model<NX, NU> {
  using Base = Model<NX, NU>;
  using typename Base::MatA;
  using typename Base::MatB;
  using typename Base::U;
  using typename Base::X;
  std::shared_ptr<const Model<NX, NU>> inner;
  X bias;
  explicit BiasedModel(std::shared_ptr<const Model<NX, NU>> m)
      : inner(std::move(m)), bias(X::Zero(inner->nx())) {}
  int nx() const override { return inner->nx(); }
  int nu() const override { return inner->nu(); }
  int nq() const override { return inner->nq(); }
  std::string name() const override { return inner->name(); }
  std::unique_ptr<ModelData> create_data() const override {
    return std::make_unique<WrapperData>(*inner);
  }
  void flow(ModelData& data, const X& x, const U& u, X& xd) const override {
    inner->flow(inner_data(data), x, u, xd);
    xd += bias;
  }
  void analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                         MatB& B) const override {
    inner->jacobian(inner_data(data), x, u, A, B);
  }
  void flow_jacobian(ModelData& data, const X& x, const U& u, X& xd, MatA& A,
                     MatB& B) const override {
    inner->flow_jacobian(inner_data(data), x, u, xd, A, B);
    xd += bias;
  }
  void position_rate(ModelData& data, const X& x, const U& u, X& xd, MatA* A,
                     MatB* B) const override {
    inner->position_rate(inner_data(data), x, u, xd, A, B);
    xd.head(nq()) += bias.head(nq());  // the only rows a position rate defines
  }
};

// First-order lags between the commands and an inner model's inputs (rotor speeds, motor
// torque loops): state [x, a] with a the inputs that act, input u the commands,
// a_i' = (u_i - a_i) / tau_i, tau_i the rise constant where u_i > a_i, else the fall one.
// The state has no positions-then-velocities split (integrate with euler or rk4).
template <int NX, int NU>
struct ActuatorLagModel : Model<NX + NU, NU> {
  static constexpr int N = NX + NU;
  using Base = Model<N, NU>;
  using typename Base::MatA;
  using typename Base::MatB;
  using typename Base::U;
  using typename Base::X;
  std::shared_ptr<const Model<NX, NU>> inner;
  Eigen::Matrix<double, NU, 1> rise, fall;  // 1 / tau [1/s]
  ActuatorLagModel(std::shared_ptr<const Model<NX, NU>> m, const Eigen::VectorXd& tau_rise,
                   const Eigen::VectorXd& tau_fall)
      : inner(std::move(m)) {
    if (tau_rise.size() != NU || tau_fall.size() != NU)
      throw std::invalid_argument("ActuatorLagModel: tau_rise and tau_fall need " +
                                  std::to_string(NU) + " entries (one per input)");
    if (!((tau_rise.array() > 0).all() && (tau_fall.array() > 0).all() &&
          tau_rise.allFinite() && tau_fall.allFinite()))
      throw std::invalid_argument("ActuatorLagModel: time constants must be > 0 s");
    rise = tau_rise.cwiseInverse();
    fall = tau_fall.cwiseInverse();
  }
  int nx() const override { return N; }
  int nu() const override { return NU; }
  int nq() const override { return 0; }
  std::string name() const override { return inner->name() + "+lag"; }
  std::unique_ptr<ModelData> create_data() const override {
    return std::make_unique<WrapperData>(*inner);
  }
  Eigen::Matrix<double, NU, 1> rates(const X& x, const U& u) const {
    Eigen::Matrix<double, NU, 1> r;
    for (int i = 0; i < NU; ++i) r[i] = u[i] > x[NX + i] ? rise[i] : fall[i];
    return r;
  }
  void flow(ModelData& data, const X& x, const U& u, X& xd) const override {
    typename Model<NX, NU>::X xi = x.template head<NX>(), fi;
    const U a = x.template tail<NU>();
    inner->flow(inner_data(data), xi, a, fi);
    xd.template head<NX>() = fi;
    xd.template tail<NU>() = rates(x, u).cwiseProduct(u - a);
  }
  void analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                         MatB& B) const override {
    typename Model<NX, NU>::X xi = x.template head<NX>();
    const U a = x.template tail<NU>();
    typename Model<NX, NU>::MatA Ai;
    typename Model<NX, NU>::MatB Bi;
    inner->jacobian(inner_data(data), xi, a, Ai, Bi);
    A.setZero();
    B.setZero();
    A.template topLeftCorner<NX, NX>() = Ai;
    A.template topRightCorner<NX, NU>() = Bi;
    const auto r = rates(x, u);
    A.template bottomRightCorner<NU, NU>().diagonal() = -r;
    B.template bottomRows<NU>().diagonal() = r;
  }
};

}  // namespace nocgym
