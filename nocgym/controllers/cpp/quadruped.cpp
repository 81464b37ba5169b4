// QuadrupedModel on pinocchio: ABA and its analytical derivatives, the contact model of
// eq. 3.34 at the feet and its exact derivatives, and the Z-Y-X Euler-angle base pose.
#include "quadruped.hpp"

#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <cmath>
#include <stdexcept>

namespace nocgym {

namespace pin = pinocchio;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

namespace {

Matrix3d skew(const Vector3d& v) {
  Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// R = Rz(yaw) Ry(pitch) Rx(roll) and its partial derivatives.
struct EulerZYX {
  double cr, sr, cp, sp, cy, sy;
  Matrix3d Rx, Ry, Rz, R;
  explicit EulerZYX(const Vector3d& e)
      : cr(std::cos(e[0])), sr(std::sin(e[0])), cp(std::cos(e[1])), sp(std::sin(e[1])),
        cy(std::cos(e[2])), sy(std::sin(e[2])) {
    Rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
    Ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
    Rz << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
    R = Rz * Ry * Rx;
  }
  // Body angular velocity w = T de/dt; its inverse maps w to the angle rates.
  Matrix3d T() const {
    Matrix3d t;
    t << 1, 0, -sp, 0, cr, sr * cp, 0, -sr, cr * cp;
    return t;
  }
  Matrix3d Tinv() const {
    const double tp = sp / cp;
    Matrix3d t;
    t << 1, sr * tp, cr * tp, 0, cr, -sr, 0, sr / cp, cr / cp;
    return t;
  }
  // d(Tinv w)/de (3 x 3).
  Matrix3d dTinv_w(const Vector3d& w) const {
    const double tp = sp / cp, sec2 = 1 / (cp * cp);
    const double a = sr * w[1] + cr * w[2], b = cr * w[1] - sr * w[2];
    Matrix3d d;
    d << b * tp, a * sec2, 0,  //
        -a, 0, 0,              //
        b / cp, a * sp * sec2, 0;
    return d;
  }
  // d(R v)/de (3 x 3): dR/droll = R [ex], dR/dpitch = R [Rx' ey], dR/dyaw = [ez] R.
  Matrix3d dR_v(const Vector3d& v) const {
    Matrix3d d;
    d.col(0) = R * Vector3d::UnitX().cross(v);
    d.col(1) = R * (Rx.transpose() * Vector3d::UnitY()).cross(v);
    d.col(2) = Vector3d::UnitZ().cross(R * v);
    return d;
  }
};

double sigmoid(double z) { return 1 / (1 + std::exp(-z)); }

// A foot centre r (in joint j's frame, rotation R, centre velocity wl in that frame): its
// point Jacobian Jp (world axes), the derivative of its velocity in q, dpdot_dq, and the
// joint's angular Jacobian (joint frame). Needs a kinematics pass that filled data.J,
// oMi and ov.
// Jl, dnu_dq and dnu_dv are 6 x nv work arrays.
template <class JpOut, class DqOut>
void foot_derivatives(const pin::Model& m, pin::Data& d, int j, const Vector3d& r,
                      const Matrix3d& R, const Vector3d& wl, JpOut&& Jp, DqOut&& dpdot_dq,
                      Mat3X& J_angular, Mat6X& Jl, Mat6X& dnu_dq, Mat6X& dnu_dv) {
  // Pinocchio writes only the columns of the joint's ancestors.
  Jl.setZero();
  dnu_dq.setZero();
  dnu_dv.setZero();
  pin::getJointJacobian(m, d, j, pin::LOCAL, Jl);
  pin::getJointVelocityDerivatives(m, d, j, pin::LOCAL, dnu_dq, dnu_dv);
  const Matrix3d rx = skew(r);
  J_angular = Jl.bottomRows<3>();
  Jp.noalias() = R * (Jl.topRows<3>() - rx * J_angular);
  dpdot_dq.noalias() =
      R * (dnu_dq.topRows<3>() - rx * dnu_dq.bottomRows<3>() - skew(wl) * J_angular);
}

}  // namespace

struct QuadrupedModel::Impl {
  pin::Model model;
};

namespace {

using Forces = std::vector<pin::Force, Eigen::aligned_allocator<pin::Force>>;

// Pinocchio's Data and the work arrays of one evaluation, sized once: the solvers call the
// flow thousands of times per update, and a heap allocation costs about as much as a
// joint's share of ABA.
struct QuadrupedData : ModelData {
  pin::Data pin;
  VectorXd q, v, tau;
  Forces fext;
  Mat6X Jl, dnu_dq, dnu_dv;  // one foot's joint Jacobian and velocity derivatives
  MatrixXd Jc, G, Minv, D;
  Mat3X J_angular;
  QuadrupedData(const pin::Model& m, int feet)
      : pin(m), q(m.nq), v(m.nv), tau(VectorXd::Zero(m.nv)), fext(m.njoints),
        Jl(6, m.nv), dnu_dq(6, m.nv), dnu_dv(6, m.nv), Jc(3 * feet, m.nv),
        G(3 * feet, 2 * m.nv), Minv(m.nv, m.nv), D(m.nv, 2 * m.nv), J_angular(3, m.nv) {}
};

QuadrupedData& quadruped_data(ModelData& data) { return static_cast<QuadrupedData&>(data); }
pin::Data& pin_data(ModelData& data) { return quadruped_data(data).pin; }

}  // namespace

QuadrupedModel::QuadrupedModel(const std::vector<JointSpec>& joints,
                               const std::vector<std::pair<int, Vector3d>>& feet,
                               double foot_radius, double gravity, const ContactSpec& contact)
    : impl_(std::make_unique<Impl>()), feet_(feet), radius_(foot_radius) {
  if (joints.empty() || joints[0].type != "free" || joints[0].parent != 0)
    throw std::invalid_argument("QuadrupedModel: joint 1 must be the free flyer on the world");
  pin::Model& m = impl_->model;
  for (size_t i = 0; i < joints.size(); ++i) {
    const JointSpec& j = joints[i];
    if (j.parent < 0 || j.parent > (int)i)
      throw std::invalid_argument("QuadrupedModel: joint " + std::to_string(i + 1) +
                                  " has parent " + std::to_string(j.parent) +
                                  ", which is not an earlier joint");
    if (i > 0 && j.type == "free")
      throw std::invalid_argument("QuadrupedModel: only joint 1 may be a free flyer");
    if (!(j.mass >= 0)) throw std::invalid_argument("QuadrupedModel: a body mass is negative");
    const pin::SE3 placement(j.rotation, j.translation);
    const std::string name = "joint" + std::to_string(i + 1);
    pin::JointIndex id;
    if (j.type == "free")
      id = m.addJoint(j.parent, pin::JointModelFreeFlyer(), placement, name);
    else if (j.type == "rx")
      id = m.addJoint(j.parent, pin::JointModelRX(), placement, name);
    else if (j.type == "ry")
      id = m.addJoint(j.parent, pin::JointModelRY(), placement, name);
    else if (j.type == "rz")
      id = m.addJoint(j.parent, pin::JointModelRZ(), placement, name);
    else if (j.type == "revolute")
      id = m.addJoint(j.parent, pin::JointModelRevoluteUnaligned(j.axis.normalized()), placement,
                      name);
    else
      throw std::invalid_argument("QuadrupedModel: unknown joint type '" + j.type +
                                  "' (free, rx, ry, rz, revolute)");
    m.appendBodyToJoint(id, pin::Inertia(j.mass, j.com, j.inertia), pin::SE3::Identity());
  }
  if (m.nq != m.nv + 1)
    throw std::invalid_argument("QuadrupedModel: only the free flyer may have nq != nv");
  m.gravity.linear(Vector3d(0, 0, -gravity));
  nv_ = m.nv;
  for (const auto& [parent, r] : feet_)
    if (parent < 1 || parent >= m.njoints)
      throw std::invalid_argument("QuadrupedModel: a foot's parent joint " +
                                  std::to_string(parent) + " is not in the model");
  if (!(foot_radius >= 0)) throw std::invalid_argument("QuadrupedModel: foot radius < 0");
  set_contact(contact);
  offsets_ = VectorXd::Zero(feet_.size());
}

QuadrupedModel::~QuadrupedModel() = default;

std::unique_ptr<ModelData> QuadrupedModel::create_data() const {
  return std::make_unique<QuadrupedData>(impl_->model, (int)feet_.size());
}

ModelData& QuadrupedModel::caller_data() const {
  if (!caller_data_) caller_data_ = create_data();
  return *caller_data_;
}

void QuadrupedModel::set_ground(const Vector3d& normal, const VectorXd& offsets) {
  const double n = normal.norm();
  if (!(n > 0) || !normal.allFinite() || !offsets.allFinite())
    throw std::invalid_argument("ground: the normal must be non-zero and the offsets finite");
  if (offsets.size() != 1 && offsets.size() != (long)feet_.size())
    throw std::invalid_argument("ground: one offset, or one per foot (" +
                                std::to_string(feet_.size()) + ")");
  normal_ = normal / n;
  offsets_ = offsets.size() == 1 ? VectorXd::Constant(feet_.size(), offsets[0]) : offsets;
  offsets_ /= n;
}

void QuadrupedModel::set_contact(const ContactSpec& c) {
  if (!(c.stiffness >= 0 && c.damping >= 0 && c.stiffness_sharpness > 0 &&
        c.damping_sharpness > 0 && std::isfinite(c.stiffness) && std::isfinite(c.damping)))
    throw std::invalid_argument(
        "contact: stiffness and damping must be finite and >= 0, the sharpness values > 0");
  contact_ = c;
}

double QuadrupedModel::mass() const {
  double m = 0;
  for (const auto& in : impl_->model.inertias) m += in.mass();
  return m;
}

void QuadrupedModel::check(const X& x, const U& u) const {
  if (x.size() != nx() || u.size() != nu())
    throw std::invalid_argument("quadruped: state must have " + std::to_string(nx()) +
                                " entries and input " + std::to_string(nu()));
}

namespace {

// Pinocchio's (q, v) of the state x into q (nv + 1) and v (nv); returns the base's angles.
EulerZYX configure(const VectorXd& x, int nv, VectorXd& q, VectorXd& v) {
  const EulerZYX e(x.segment<3>(3));
  q.head<3>() = x.head<3>();
  q.segment<4>(3) = Eigen::Quaterniond(e.R).coeffs();  // x, y, z, w
  q.tail(nv - 6) = x.segment(6, nv - 6);
  v = x.tail(nv);
  return e;
}

}  // namespace

std::pair<VectorXd, VectorXd> QuadrupedModel::configuration(const VectorXd& x) const {
  if (x.size() != nx())
    throw std::invalid_argument("quadruped: state must have " + std::to_string(nx()) +
                                " entries");
  VectorXd q(nv_ + 1), v(nv_);
  configure(x, nv_, q, v);
  return {q, v};
}


// Forces (world) of one foot: lambda = n k exp(-alpha_k h) - d sig(-alpha_d h) pdot.
static Vector3d contact_force(const ContactSpec& c, const Vector3d& n, double h,
                              const Vector3d& pdot, Vector3d* dF_dh, double* sig) {
  const double spring = c.stiffness * std::exp(-c.stiffness_sharpness * h);
  const double s = sigmoid(-c.damping_sharpness * h);
  if (dF_dh) {
    *dF_dh = -c.stiffness_sharpness * spring * n +
             c.damping_sharpness * c.damping * s * (1 - s) * pdot;
    *sig = s;
  }
  return spring * n - c.damping * s * pdot;
}

void QuadrupedModel::flow(ModelData& data, const X& x, const U& u, X& xdot) const {
  check(x, u);
  const pin::Model& m = impl_->model;
  QuadrupedData& w = quadruped_data(data);
  pin::Data& d = w.pin;
  const EulerZYX e = configure(x, nv_, w.q, w.v);
  const VectorXd &q = w.q, &v = w.v;
  pin::forwardKinematics(m, d, q, v);
  Forces& fext = w.fext;
  std::fill(fext.begin(), fext.end(), pin::Force::Zero());
  for (size_t i = 0; i < feet_.size(); ++i) {
    const auto& [j, r] = feet_[i];
    const pin::SE3& M = d.oMi[j];
    const Vector3d p = M.act(r);
    const pin::Motion& nu = d.v[j];
    const Vector3d pdot = M.rotation() * (nu.linear() + nu.angular().cross(r));
    const double h = normal_.dot(p) - offsets_[i] - radius_;
    const Vector3d F = contact_force(contact_, normal_, h, pdot, nullptr, nullptr);
    const Vector3d f = M.rotation().transpose() * F;
    fext[j] += pin::Force(f, r.cross(f));
  }
  w.tau.tail(nv_ - 6) = u;  // the base's 6 rows stay 0
  pin::aba(m, d, q, v, w.tau, fext, pin::Convention::LOCAL);
  xdot.resize(nx());
  xdot.head<3>() = e.R * v.head<3>();
  xdot.segment<3>(3) = e.Tinv() * v.segment<3>(3);
  xdot.segment(6, nv_ - 6) = v.tail(nv_ - 6);
  xdot.tail(nv_) = d.ddq;
}

void QuadrupedModel::position_rate(ModelData&, const X& x, const U& u, X& xdot, MatA* A,
                                   MatB* B) const {
  check(x, u);
  const int n = nv_;
  const EulerZYX e(x.segment<3>(3));
  const Vector3d vl = x.segment<3>(n), w = x.segment<3>(n + 3);
  xdot.resize(nx());
  xdot.head<3>() = e.R * vl;
  xdot.segment<3>(3) = e.Tinv() * w;
  xdot.segment(6, n - 6) = x.segment(n + 6, n - 6);
  if (!A) return;
  A->setZero(nx(), nx());
  B->setZero(nx(), nu());
  A->block<3, 3>(0, 3) = e.dR_v(vl);
  A->block<3, 3>(0, n) = e.R;
  A->block<3, 3>(3, 3) = e.dTinv_w(w);
  A->block<3, 3>(3, n + 3) = e.Tinv();
  A->block(6, n + 6, n - 6, n - 6).setIdentity();
}

void QuadrupedModel::analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                                       MatB& B) const {
  X f;
  flow_jacobian(data, x, u, f, A, B);
}

void QuadrupedModel::flow_jacobian(ModelData& data, const X& x, const U& u, X& xdot, MatA& A,
                                   MatB& B) const {
  if (finite_differences) {
    flow(data, x, u, xdot);
    fd_jacobian(data, x, u, A, B);
    return;
  }
  check(x, u);
  const pin::Model& m = impl_->model;
  QuadrupedData& w = quadruped_data(data);
  pin::Data& d = w.pin;
  const int n = nv_, nf = (int)feet_.size();
  const EulerZYX e = configure(x, n, w.q, w.v);
  const VectorXd &q = w.q, &v = w.v;
  // Contact forces from the feet's positions and velocities.
  pin::forwardKinematics(m, d, q, v);
  Forces& fext = w.fext;
  std::fill(fext.begin(), fext.end(), pin::Force::Zero());
  struct FootState {
    Matrix3d R;
    Vector3d wl, f, dF_dh;
    double sig;
  };
  constexpr int kMaxFeet = 8;
  if (nf > kMaxFeet) throw std::invalid_argument("quadruped: at most 8 feet");
  FootState fs[kMaxFeet];
  for (int i = 0; i < nf; ++i) {
    const auto& [j, r] = feet_[i];
    const pin::SE3& M = d.oMi[j];
    FootState& s = fs[i];
    s.R = M.rotation();
    const pin::Motion& nu = d.v[j];
    s.wl = nu.linear() + nu.angular().cross(r);  // the centre's velocity, joint frame
    const double h = normal_.dot(M.act(r)) - offsets_[i] - radius_;
    const Vector3d F = contact_force(contact_, normal_, h, s.R * s.wl, &s.dF_dh, &s.sig);
    s.f = s.R.transpose() * F;
    fext[j] += pin::Force(s.f, r.cross(s.f));
  }
  w.tau.tail(n - 6) = u;
  // Also fills data.J, data.oMi and data.ov, which the foot derivatives below read.
  pin::computeABADerivatives(m, d, q, v, w.tau, fext);
  // Contact terms: the generalized force is Jp' F (Jp the centre's point Jacobian, world
  // axes). Stacked over the feet, d(Jp' F) = Jc' G with G = [dF/dq, dF/dv], where
  // dF/dq = dF/dh n' Jp - d sig dpdot/dq and dF/dv = -d sig Jp. Pinocchio's derivative
  // holds f fixed in the joint frame, so the rotation of a world-fixed F adds R [f]x J_ang.
  MatrixXd &Jc = w.Jc, &G = w.G;
  Mat3X& J_angular = w.J_angular;
  for (int i = 0; i < nf; ++i) {
    const auto& [j, r] = feet_[i];
    const FootState& s = fs[i];
    auto Jp = Jc.middleRows(3 * i, 3);
    auto Gq = G.block(3 * i, 0, 3, n);
    foot_derivatives(m, d, j, r, s.R, s.wl, Jp, Gq, J_angular, w.Jl, w.dnu_dq,
                     w.dnu_dv);  // Gq: dpdot/dq for now
    Gq *= -contact_.damping * s.sig;
    Gq.noalias() += s.dF_dh * (normal_.transpose() * Jp);
    Gq.noalias() += s.R * skew(s.f) * J_angular;
    G.block(3 * i, n, 3, n) = -contact_.damping * s.sig * Jp;
  }
  // Pinocchio fills the upper triangle of M^-1.
  MatrixXd& Minv = w.Minv;
  Minv = d.Minv.triangularView<Eigen::Upper>();
  Minv.triangularView<Eigen::StrictlyLower>() = Minv.transpose();
  MatrixXd& D = w.D;  // d(ddq)/d(tangent q, v)
  D.leftCols(n) = d.ddq_dq;
  D.rightCols(n) = d.ddq_dv;
  D.noalias() += (Minv * Jc.transpose()) * G;
  // State rows. Tangent-space perturbations of pinocchio's q from the state's: the
  // translation is local (R' dp), the rotation local (T de), the joints as they are.
  A.setZero(nx(), nx());
  B.setZero(nx(), nu());
  A.block<3, 3>(0, 3) = e.dR_v(v.head<3>());
  A.block<3, 3>(0, n) = e.R;
  A.block<3, 3>(3, 3) = e.dTinv_w(v.segment<3>(3));
  A.block<3, 3>(3, n + 3) = e.Tinv();
  A.block(6, n + 6, n - 6, n - 6).setIdentity();
  auto Aq = A.bottomLeftCorner(n, n);
  Aq.leftCols<3>().noalias() = D.leftCols<3>() * e.R.transpose();
  Aq.middleCols<3>(3).noalias() = D.middleCols<3>(3) * e.T();
  Aq.rightCols(n - 6) = D.middleCols(6, n - 6);
  A.bottomRightCorner(n, n) = D.rightCols(n);
  B.bottomRows(n) = Minv.rightCols(n - 6);
  xdot.resize(nx());
  xdot.head<3>() = e.R * v.head<3>();
  xdot.segment<3>(3) = e.Tinv() * v.segment<3>(3);
  xdot.segment(6, n - 6) = v.tail(n - 6);
  xdot.tail(n) = d.ddq;
}

MatrixXd QuadrupedModel::foot_positions(ModelData& data, const VectorXd& x) const {
  const pin::Model& m = impl_->model;
  pin::Data& d = pin_data(data);
  const auto [q, v] = configuration(x);
  pin::forwardKinematics(m, d, q);
  MatrixXd P(feet_.size(), 3);
  for (size_t i = 0; i < feet_.size(); ++i)
    P.row(i) = d.oMi[feet_[i].first].act(feet_[i].second).transpose();
  return P;
}

MatrixXd QuadrupedModel::contact_forces(ModelData& data, const VectorXd& x,
                                        MatrixXd* dF_dx) const {
  const pin::Model& m = impl_->model;
  pin::Data& d = pin_data(data);
  const int n = nv_;
  const auto [q, v] = configuration(x);
  pin::computeForwardKinematicsDerivatives(m, d, q, v, VectorXd::Zero(n));
  const EulerZYX e(x.segment<3>(3));
  MatrixXd F(feet_.size(), 3);
  if (dF_dx) dF_dx->setZero(3 * feet_.size(), nx());
  for (size_t i = 0; i < feet_.size(); ++i) {
    const auto& [j, r] = feet_[i];
    const pin::SE3& M = d.oMi[j];
    const Matrix3d& R = M.rotation();
    const pin::Motion& nu = d.v[j];
    const Vector3d wl = nu.linear() + nu.angular().cross(r);
    const Vector3d pdot = R * wl;
    const double h = normal_.dot(M.act(r)) - offsets_[i] - radius_;
    Vector3d dF_dh;
    double sig;
    F.row(i) = contact_force(contact_, normal_, h, pdot, &dF_dh, &sig).transpose();
    if (!dF_dx) continue;
    Mat3X Jp(3, n), dpdot_dq(3, n), J_angular(3, n);
    Mat6X Jl(6, n), dnu_dq(6, n), dnu_dv(6, n);
    foot_derivatives(m, d, j, r, R, wl, Jp, dpdot_dq, J_angular, Jl, dnu_dq, dnu_dv);
    const Mat3X dq = dF_dh * (normal_.transpose() * Jp) - contact_.damping * sig * dpdot_dq;
    auto rows = dF_dx->middleRows(3 * i, 3);
    rows.leftCols<3>() = dq.leftCols<3>() * e.R.transpose();
    rows.middleCols<3>(3) = dq.middleCols<3>(3) * e.T();
    rows.middleCols(6, n - 6) = dq.rightCols(n - 6);
    rows.rightCols(n) = -contact_.damping * sig * Jp;
  }
  return F;
}

}  // namespace nocgym
