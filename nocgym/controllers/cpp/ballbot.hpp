// The ballbot of thesis Paper I on the generated equations of motion.
#pragma once

#include "ballbot_model.hpp"
#include "model.hpp"

namespace nocgym {

// The ballbot of thesis Paper I (eq. 3.6 in positions-first order), generated code.
struct BallbotModel : Model<ballbot::NX, ballbot::NU> {
  Eigen::Matrix<double, ballbot::NP, 1> p;
  explicit BallbotModel(const Eigen::VectorXd& params) {
    if (params.size() != ballbot::NP)
      throw std::invalid_argument("BallbotModel: expected " + std::to_string(ballbot::NP) +
                                  " parameters, got " + std::to_string(params.size()));
    p = params;
  }
  int nx() const override { return ballbot::NX; }
  int nu() const override { return ballbot::NU; }
  int nq() const override { return ballbot::NX / 2; }
  std::string name() const override { return "ballbot"; }
  void flow(ModelData&, const X& x, const U& u, X& xd) const override {
    ballbot::flow(p.data(), x.data(), u.data(), xd.data());
  }
  void analytic_jacobian(ModelData&, const X& x, const U& u, MatA& A,
                         MatB& B) const override {
    ballbot::jacobian(p.data(), x.data(), u.data(), A.data(), B.data());
  }
};

}  // namespace nocgym
