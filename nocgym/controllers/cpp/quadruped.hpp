// Whole-body quadruped model for the solvers (thesis Paper IV, eq. 3.31-3.35): pinocchio's
// rigid-body dynamics of the URDF with the smooth explicit contact model at the feet.
// Pinocchio stays inside quadruped.cpp; this header is all the rest of the core sees.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "model.hpp"

namespace nocgym {

// One joint of the kinematic tree, in pinocchio's order (joint 1 is the free flyer).
struct JointSpec {
  int parent;                   // index of the parent joint (0 = the world)
  std::string type;             // "free", "rx", "ry", "rz" or "revolute" (about `axis`)
  Eigen::Vector3d axis;         // for "revolute"
  Eigen::Matrix3d rotation;     // placement of the joint in its parent's frame
  Eigen::Vector3d translation;  //
  double mass;                  // the body the joint carries
  Eigen::Vector3d com;          // in the joint frame
  Eigen::Matrix3d inertia;      // about the centre of mass
};

// exp-spring / sigmoid-damper contact (eq. 3.34) on the ground n . p = offset_i under foot
// i (a plane, or a step per foot): with h the foot sphere's height above it,
//   lambda = n k exp(-alpha_k h) - d sig(-alpha_d h) p_dot.
struct ContactSpec {
  double stiffness = 0, stiffness_sharpness = 0, damping = 0, damping_sharpness = 0;
};

// State (36): base position (world), roll, pitch, yaw (Z-Y-X, base to world), the 12 joint
// angles, then pinocchio's free-flyer twist (linear, angular velocity in the base frame) and
// the 12 joint rates. Input: the 12 joint torques.
class QuadrupedModel : public Model<Dynamic, Dynamic> {
 public:
  QuadrupedModel(const std::vector<JointSpec>& joints,
                 const std::vector<std::pair<int, Eigen::Vector3d>>& feet, double foot_radius,
                 double gravity, const ContactSpec& contact);
  ~QuadrupedModel() override;
  int nx() const override { return 2 * nv_; }
  int nu() const override { return nv_ - 6; }
  int nq() const override { return nv_; }
  std::string name() const override { return "quadruped"; }
  // Pinocchio's Data of the model.
  std::unique_ptr<ModelData> create_data() const override;
  void flow(ModelData& data, const X& x, const U& u, X& xdot) const override;
  void analytic_jacobian(ModelData& data, const X& x, const U& u, MatA& A,
                         MatB& B) const override;
  void flow_jacobian(ModelData& data, const X& x, const U& u, X& xdot, MatA& A,
                     MatB& B) const override;
  void position_rate(ModelData& data, const X& x, const U& u, X& xdot, MatA* A,
                     MatB* B) const override;

  // The ground under each foot: n . p = offsets[i] (one offset: the same plane for all).
  void set_ground(const Eigen::Vector3d& normal, const VectorXd& offsets);
  void set_contact(const ContactSpec& c);
  const ContactSpec& contact() const { return contact_; }
  Eigen::Vector3d ground_normal() const { return normal_; }
  VectorXd ground_offsets() const { return offsets_; }
  int feet() const { return (int)feet_.size(); }
  double mass() const;
  // Contact forces (world, one row per foot) and their Jacobian d(vec F)/dx (3 rows per foot).
  MatrixXd contact_forces(ModelData& data, const VectorXd& x, MatrixXd* dF_dx) const;
  // Foot centres (world, one row per foot).
  MatrixXd foot_positions(ModelData& data, const VectorXd& x) const;
  // Pinocchio's (q, v): q with the quaternion (x, y, z, w) of the Z-Y-X angles.
  std::pair<VectorXd, VectorXd> configuration(const VectorXd& x) const;
  // A data of the model's own, made once, for the calls from Python between solves (one
  // caller at a time: they hold the GIL; the solvers use data of their own). Allocating
  // a data costs more than the forward kinematics the controllers call every step.
  ModelData& caller_data() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int nv_;
  std::vector<std::pair<int, Eigen::Vector3d>> feet_;
  double radius_;
  ContactSpec contact_;
  Eigen::Vector3d normal_{0, 0, 1};
  VectorXd offsets_;
  mutable std::unique_ptr<ModelData> caller_data_;
  void check(const X& x, const U& u) const;
};

}  // namespace nocgym
