// Python bindings of the optimal control core: models, the size-dispatched solver, DARE.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "ballbot.hpp"
#include "models.hpp"
#include "quadruped.hpp"
#include "solver.hpp"

namespace py = pybind11;
using namespace nocgym;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

// How this module was compiled: the instruction sets the compiler could use (a portable
// build has none beyond x86-64's SSE2; NOCGYM_NATIVE=1 this machine's), so that
// benchmark figures can say which build they timed.
py::dict build_info() {
  py::list isa;
#ifdef __SSE4_2__
  isa.append("sse4.2");
#endif
#ifdef __AVX__
  isa.append("avx");
#endif
#ifdef __AVX2__
  isa.append("avx2");
#endif
#ifdef __FMA__
  isa.append("fma");
#endif
#ifdef __AVX512F__
  isa.append("avx512f");
#endif
  py::dict d;
  d["instruction_sets"] = isa;
#ifdef _OPENMP
  d["openmp"] = true;
#else
  d["openmp"] = false;
#endif
  d["eigen"] = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
               "." + std::to_string(EIGEN_MINOR_VERSION);
  return d;
}

Integrator parse_integrator(const std::string& s) {
  if (s == "euler") return Integrator::Euler;
  if (s == "rk4") return Integrator::RK4;
  if (s == "symplectic_euler") return Integrator::SymplecticEuler;
  if (s == "discrete") return Integrator::Discrete;
  throw std::invalid_argument("unknown integrator '" + s +
                              "' (euler, rk4, symplectic_euler, discrete)");
}

void need_shape(const RowMat& m, long rows, long cols, const char* what) {
  if (m.rows() != rows || m.cols() != cols)
    throw std::invalid_argument(std::string(what) + " must have shape (" + std::to_string(rows) +
                                ", " + std::to_string(cols) + "), got (" +
                                std::to_string(m.rows()) + ", " + std::to_string(m.cols()) + ")");
  if (!m.allFinite() && std::string(what).find("bound") == std::string::npos)
    throw std::invalid_argument(std::string(what) + " has NaN or inf entries");
}
void need_size(const VectorXd& v, long n, const char* what) {
  if (v.size() != n)
    throw std::invalid_argument(std::string(what) + " must have " + std::to_string(n) +
                                " entries, got " + std::to_string(v.size()));
}

// What Python sees of a solver, whatever its compiled state and input sizes.
struct SolverIface {
  virtual ~SolverIface() = default;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  virtual int horizon() const = 0;
  virtual double dt() const = 0;
  virtual void set_weights(const RowMat& Q, const RowMat& R, const RowMat& H) = 0;
  virtual void set_reference(const RowMat& xr, const RowMat& ur) = 0;
  virtual void set_angles(const VectorXd& mask) = 0;
  virtual void set_waypoints(const std::vector<std::tuple<VectorXd, RowMat, double, double>>&) = 0;
  virtual void set_state_bounds(const VectorXd& lo, const VectorXd& hi, const VectorXd& w) = 0;
  virtual void set_input_bounds(const VectorXd& lo, const VectorXd& hi, const VectorXd& w) = 0;
  virtual void set_clamp(const VectorXd& lo, const VectorXd& hi) = 0;
  virtual void set_soft_gain(double initial, double growth, double max) = 0;
  virtual void set_options(int max_iterations, double tolerance, int max_line_search,
                           double alpha_decay) = 0;
  virtual void set_trajectory(const RowMat& xs, const RowMat& us,
                              const py::array_t<double>& K) = 0;
  virtual RowMat states() const = 0;
  virtual RowMat inputs() const = 0;
  virtual py::array_t<double> gains() const = 0;
  virtual RowMat defects() const = 0;
  virtual SolveInfo solve_ilqr(const VectorXd& x0) = 0;
  virtual SolveInfo solve_gnms(const VectorXd& x0) = 0;
  virtual SolveInfo rti(const VectorXd& x0) = 0;
  virtual double prepare() = 0;
  virtual void shift(int n) = 0;
  virtual VectorXd policy(int k, const VectorXd& x) const = 0;
  virtual VectorXd predict(const VectorXd& x0, double duration) const = 0;
  virtual std::tuple<VectorXd, MatrixXd, MatrixXd> step(const VectorXd& x,
                                                        const VectorXd& u) const = 0;
  virtual std::pair<MatrixXd, MatrixXd> lqr(const VectorXd& x, const VectorXd& u,
                                            const RowMat& Q, const RowMat& R) const = 0;
  virtual double cost(const RowMat& xs, const RowMat& us) const = 0;
  virtual double rollout(const VectorXd& x0) = 0;
  virtual void set_threads(int n) = 0;
  virtual void set_node_linearization(bool on) = 0;
};

template <int NX, int NU>
struct SolverImpl : SolverIface {
  using S = Solver<NX, NU>;
  using X = typename S::X;
  using U = typename S::U;
  S s;
  SolverImpl(std::shared_ptr<const Model<NX, NU>> m, int N, double dt, Integrator integ, int sub)
      : s(std::move(m), N, dt, integ, sub) {}
  int nx() const override { return s.nx; }
  int nu() const override { return s.nu; }
  int horizon() const override { return s.N; }
  double dt() const override { return s.dt; }
  X x_of(const VectorXd& v, const char* what) const {
    need_size(v, s.nx, what);
    return X(v);
  }
  U u_of(const VectorXd& v, const char* what) const {
    need_size(v, s.nu, what);
    return U(v);
  }
  void set_weights(const RowMat& Q, const RowMat& R, const RowMat& H) override {
    need_shape(Q, s.nx, s.nx, "Q");
    need_shape(R, s.nu, s.nu, "R");
    need_shape(H, s.nx, s.nx, "H");
    if (Eigen::LLT<MatrixXd>(MatrixXd(R)).info() != Eigen::Success)
      throw std::invalid_argument("R must be symmetric positive definite");
    s.Q = Q;
    s.R = R;
    s.H = H;
  }
  void set_reference(const RowMat& xr, const RowMat& ur) override {
    need_shape(xr, s.N + 1, s.nx, "state reference");
    need_shape(ur, s.N, s.nu, "input reference");
    for (int k = 0; k <= s.N; ++k) s.x_ref[k] = xr.row(k).transpose();
    for (int k = 0; k < s.N; ++k) s.u_ref[k] = ur.row(k).transpose();
  }
  void set_angles(const VectorXd& mask) override { s.angle = x_of(mask, "angle mask"); }
  void set_waypoints(
      const std::vector<std::tuple<VectorXd, RowMat, double, double>>& wps) override {
    std::vector<typename S::Waypoint> out;
    for (const auto& [x, W, t, rho] : wps) {
      need_shape(W, s.nx, s.nx, "waypoint weight");
      if (!(rho > 0)) throw std::invalid_argument("waypoint spread rho must be > 0");
      out.push_back({x_of(x, "waypoint state"), typename S::MatA(W), t, rho});
    }
    s.waypoints = std::move(out);
  }
  static void check_bounds(const VectorXd& lo, const VectorXd& hi, const VectorXd& w,
                           const char* what) {
    if ((lo.array() > hi.array()).any())
      throw std::invalid_argument(std::string(what) + ": a lower bound exceeds its upper bound");
    if ((w.array() < 0).any() || !w.allFinite())
      throw std::invalid_argument(std::string(what) + ": weights must be finite and >= 0");
  }
  void set_state_bounds(const VectorXd& lo, const VectorXd& hi, const VectorXd& w) override {
    s.x_lo = x_of(lo, "state lower bound");
    s.x_hi = x_of(hi, "state upper bound");
    s.x_w = x_of(w, "state bound weight");
    check_bounds(lo, hi, w, "state bounds");
  }
  void set_input_bounds(const VectorXd& lo, const VectorXd& hi, const VectorXd& w) override {
    s.u_lo = u_of(lo, "input lower bound");
    s.u_hi = u_of(hi, "input upper bound");
    s.u_w = u_of(w, "input bound weight");
    check_bounds(lo, hi, w, "input bounds");
  }
  void set_clamp(const VectorXd& lo, const VectorXd& hi) override {
    s.clamp_lo = u_of(lo, "input clamp lower");
    s.clamp_hi = u_of(hi, "input clamp upper");
    check_bounds(lo, hi, VectorXd::Zero(lo.size()), "input clamp");
  }
  void set_soft_gain(double initial, double growth, double max) override {
    if (!(initial > 0) || !(growth >= 1) || !(max >= initial))
      throw std::invalid_argument("soft constraint gain: initial > 0, growth >= 1, max >= initial");
    s.soft_initial = initial;
    s.soft_growth = growth;
    s.soft_max = max;
  }
  void set_options(int max_iterations, double tolerance, int max_line_search,
                   double alpha_decay) override {
    if (max_iterations < 1 || max_line_search < 1 || !(alpha_decay > 1) || !(tolerance >= 0))
      throw std::invalid_argument(
          "options: max_iterations >= 1, max_line_search >= 1, alpha_decay > 1, tolerance >= 0");
    s.max_iterations = max_iterations;
    s.tolerance = tolerance;
    s.max_line_search = max_line_search;
    s.alpha_decay = alpha_decay;
  }
  void set_trajectory(const RowMat& xs, const RowMat& us, const py::array_t<double>& K) override {
    need_shape(xs, s.N + 1, s.nx, "state trajectory");
    need_shape(us, s.N, s.nu, "input trajectory");
    auto k = K.unchecked<3>();
    if (k.shape(0) != s.N || k.shape(1) != s.nu || k.shape(2) != s.nx)
      throw std::invalid_argument("gains must have shape (N, nu, nx)");
    for (int i = 0; i <= s.N; ++i) s.xs[i] = xs.row(i).transpose();
    for (int i = 0; i < s.N; ++i) {
      s.us[i] = us.row(i).transpose();
      for (int r = 0; r < s.nu; ++r)
        for (int c = 0; c < s.nx; ++c) s.K[i](r, c) = k(i, r, c);
      s.l[i].setZero();
    }
    s.prepared = false;
  }
  RowMat states() const override {
    RowMat m(s.N + 1, s.nx);
    for (int k = 0; k <= s.N; ++k) m.row(k) = s.xs[k].transpose();
    return m;
  }
  RowMat inputs() const override {
    RowMat m(s.N, s.nu);
    for (int k = 0; k < s.N; ++k) m.row(k) = s.us[k].transpose();
    return m;
  }
  RowMat defects() const override {
    RowMat m(s.N, s.nx);
    for (int k = 0; k < s.N; ++k) m.row(k) = s.d[k].transpose();
    return m;
  }
  py::array_t<double> gains() const override {
    py::array_t<double> out({s.N, s.nu, s.nx});
    auto o = out.mutable_unchecked<3>();
    for (int i = 0; i < s.N; ++i)
      for (int r = 0; r < s.nu; ++r)
        for (int c = 0; c < s.nx; ++c) o(i, r, c) = s.K[i](r, c);
    return out;
  }
  SolveInfo solve_ilqr(const VectorXd& x0) override {
    const X x = x_of(x0, "x0");
    py::gil_scoped_release release;
    return s.solve_ilqr(x);
  }
  SolveInfo solve_gnms(const VectorXd& x0) override {
    const X x = x_of(x0, "x0");
    py::gil_scoped_release release;
    return s.solve_gnms(x);
  }
  SolveInfo rti(const VectorXd& x0) override {
    const X x = x_of(x0, "x0");
    py::gil_scoped_release release;
    return s.rti(x);
  }
  double prepare() override {
    py::gil_scoped_release release;
    return s.prepare_timed();
  }
  void shift(int n) override { s.shift(n); }
  VectorXd policy(int k, const VectorXd& x) const override { return s.policy(k, x_of(x, "x")); }
  VectorXd predict(const VectorXd& x0, double duration) const override {
    if (!(duration >= 0)) throw std::invalid_argument("prediction time must be >= 0");
    return s.predict(x_of(x0, "x0"), duration);
  }
  std::tuple<VectorXd, MatrixXd, MatrixXd> step(const VectorXd& x,
                                                const VectorXd& u) const override {
    X xn(s.nx);
    typename S::MatA a(s.nx, s.nx);
    typename S::MatB b(s.nx, s.nu);
    s.step(*s.model->create_data(), x_of(x, "x"), u_of(u, "u"), xn, &a, &b);  // as predict's
    return {xn, a, b};
  }
  std::pair<MatrixXd, MatrixXd> lqr(const VectorXd& x, const VectorXd& u, const RowMat& Q,
                                    const RowMat& R) const override {
    need_shape(Q, s.nx, s.nx, "Q");
    need_shape(R, s.nu, s.nu, "R");
    return s.lqr(x_of(x, "x"), u_of(u, "u"), Q, R);
  }
  double cost(const RowMat& xs, const RowMat& us) const override {
    need_shape(xs, s.N + 1, s.nx, "state trajectory");
    need_shape(us, s.N, s.nu, "input trajectory");
    std::vector<X> xv(s.N + 1);
    std::vector<U> uv(s.N);
    for (int k = 0; k <= s.N; ++k) xv[k] = xs.row(k).transpose();
    for (int k = 0; k < s.N; ++k) uv[k] = us.row(k).transpose();
    return s.trajectory_cost(xv, uv);
  }
  double rollout(const VectorXd& x0) override { return s.rollout(x_of(x0, "x0")); }
  void set_threads(int n) override {
    if (n < 1) throw std::invalid_argument("threads must be >= 1");
    s.threads = n;
  }
  void set_node_linearization(bool on) override { s.node_linearization = on; }
};

std::unique_ptr<SolverIface> make_solver(std::shared_ptr<ModelBase> model, int N, double dt,
                                         const std::string& integrator, int substeps,
                                         bool fixed_size) {
  const Integrator integ = parse_integrator(integrator);
  if (fixed_size) {
    if (auto m = std::dynamic_pointer_cast<const Model<12, 6>>(model))
      return std::make_unique<SolverImpl<12, 6>>(m, N, dt, integ, substeps);
    if (auto m = std::dynamic_pointer_cast<const Model<10, 3>>(model))
      return std::make_unique<SolverImpl<10, 3>>(m, N, dt, integ, substeps);
    if (auto m = std::dynamic_pointer_cast<const Model<2, 1>>(model))
      return std::make_unique<SolverImpl<2, 1>>(m, N, dt, integ, substeps);
    if (auto m = std::dynamic_pointer_cast<const Model<18, 6>>(model))  // hexrotor + rotor lag
      return std::make_unique<SolverImpl<18, 6>>(m, N, dt, integ, substeps);
  }
  auto dyn = std::dynamic_pointer_cast<const Model<Dynamic, Dynamic>>(model);
  if (!dyn) dyn = std::make_shared<DynamicAdapter>(model);
  return std::make_unique<SolverImpl<Dynamic, Dynamic>>(dyn, N, dt, integ, substeps);
}

// BiasedModel<NX, NU> as "BiasedModel<name>", and with ``lag`` ActuatorLagModel<NX, NU>
// as "ActuatorLagModel<name>" (each state size needs its compiled solver).
template <int NX, int NU>
void bind_augmented(py::module_& m, const std::string& name, bool lag) {
  using Inner = Model<NX, NU>;
  auto inner_of = [name](const std::shared_ptr<ModelBase>& model) {
    auto c = std::dynamic_pointer_cast<const Inner>(model);
    if (!c)
      throw std::invalid_argument("model must be a " + name + " model (" + std::to_string(NX) +
                                  " states, " + std::to_string(NU) + " inputs)");
    return c;
  };
  using B = BiasedModel<NX, NU>;
  py::class_<B, ModelBase, std::shared_ptr<B>>(m, ("BiasedModel" + name).c_str(),
                                                 "xdot = f(x, u) + bias (a disturbance "
                                                 "estimate); Jacobians of the inner model.")
      .def(py::init([inner_of](const std::shared_ptr<ModelBase>& model) {
             return std::make_shared<B>(inner_of(model));
           }),
           py::arg("model"))
      .def_property(
          "bias", [](const B& b) { return VectorXd(b.bias); },
          [](B& b, const VectorXd& v) {
            need_size(v, b.nx(), "bias");
            if (!v.allFinite()) throw std::invalid_argument("bias has NaN or inf entries");
            b.bias = v;
          });
  if (!lag) return;
  using L = ActuatorLagModel<NX, NU>;
  py::class_<L, ModelBase, std::shared_ptr<L>>(m, ("ActuatorLagModel" + name).c_str(),
                                                 "State [x, a]: a' = (u - a) / tau, tau_rise "
                                                 "where u > a, else tau_fall.")
      .def(py::init([inner_of](const std::shared_ptr<ModelBase>& model, const VectorXd& rise,
                               const VectorXd& fall) {
             return std::make_shared<L>(inner_of(model), rise, fall);
           }),
           py::arg("model"), py::arg("tau_rise"), py::arg("tau_fall"));
}

py::dict info_dict(const SolveInfo& i) {
  py::dict d;
  d["iterations"] = i.iterations;
  d["line_search_steps"] = i.line_search_steps;
  d["converged"] = i.converged;
  d["cost"] = i.cost;
  d["initial_cost"] = i.initial_cost;
  d["feedforward_increment"] = i.feedforward_increment;
  d["defect"] = i.defect;
  d["constraint_violation"] = i.constraint_violation;
  d["soft_gain"] = i.soft_gain;
  d["alpha"] = i.alpha;
  d["status"] = i.status;
  d["cost_history"] = i.cost_history;
  py::dict t;
  t["rollout"] = i.time.rollout;
  t["sensitivities"] = i.time.sensitivities;
  t["backward"] = i.time.backward;
  t["line_search"] = i.time.line_search;
  t["feedback"] = i.time.feedback;
  d["time"] = t;
  return d;
}

}  // namespace

PYBIND11_MODULE(_nmpc, m) {
  m.doc() = "Compiled core of nocgym's optimal control solvers (see nocgym.controllers.ocp).";
  m.attr("build") = build_info();

  py::class_<ModelBase, std::shared_ptr<ModelBase>>(m, "Model")
      .def_property_readonly("nx", &ModelBase::nx)
      .def_property_readonly("nu", &ModelBase::nu)
      .def_property_readonly("nq", &ModelBase::nq)
      .def_property_readonly("discrete", &ModelBase::discrete)
      .def_property_readonly("name", &ModelBase::name)
      .def_readwrite("finite_differences", &ModelBase::finite_differences)
      .def_readwrite("fd_step", &ModelBase::fd_step)
      .def(
          "flow",
          [](const ModelBase& self, const VectorXd& x, const VectorXd& u) {
            return self.flow_dyn(*self.create_data(), x, u);
          },
          py::arg("x"), py::arg("u"), "Continuous-time xdot (a discrete model: the next state).")
      .def(
          "jacobian",
          [](const ModelBase& self, const VectorXd& x, const VectorXd& u) {
            MatrixXd A, B;
            self.jacobian_dyn(*self.create_data(), x, u, A, B);
            return std::make_pair(A, B);
          },
          py::arg("x"), py::arg("u"), "(df/dx, df/du), analytic or by finite differences.")
      .def(
          "time_jacobian",
          [](const ModelBase& self, const VectorXd& x, const VectorXd& u, int repeats) {
            py::gil_scoped_release release;
            return self.time_jacobian(x, u, repeats);
          },
          py::arg("x"), py::arg("u"), py::arg("repeats") = 1000,
          "Seconds per Jacobian evaluation in compiled code (for the derivative benchmark).");

  py::class_<HexrotorModel, ModelBase, std::shared_ptr<HexrotorModel>>(m, "HexrotorModel")
      .def(py::init<double, const Eigen::Matrix3d&, const Eigen::Matrix<double, 4, 6>&, double>(),
           py::arg("mass"), py::arg("inertia"), py::arg("allocation"), py::arg("gravity"));
  bind_augmented<12, 6>(m, "Hexrotor", true);
  bind_augmented<ballbot::NX, ballbot::NU>(m, "Ballbot", false);
  py::class_<JointModel, ModelBase, std::shared_ptr<JointModel>>(m, "JointModel")
      .def(py::init<double, double>(), py::arg("mass"), py::arg("damping") = 0.0);
  py::class_<BallbotModel, ModelBase, std::shared_ptr<BallbotModel>>(m, "BallbotModel")
      .def(py::init<const Eigen::VectorXd&>(), py::arg("params"));
  py::class_<LinearModel, ModelBase, std::shared_ptr<LinearModel>>(m, "LinearModel")
      .def(py::init<MatrixXd, MatrixXd, VectorXd, bool, int>(), py::arg("A"), py::arg("B"),
           py::arg("c"), py::arg("discrete") = true, py::arg("nq") = 0);

  py::class_<ContactSpec>(m, "ContactModel",
                          "Smooth contact of eq. 3.34: n k exp(-alpha_k h) - d sig(-alpha_d h) "
                          "p_dot, h the foot's height above the ground plane.")
      .def(py::init([](double k, double ak, double d, double ad) {
             return ContactSpec{k, ak, d, ad};
           }),
           py::arg("stiffness"), py::arg("stiffness_sharpness"), py::arg("damping"),
           py::arg("damping_sharpness"))
      .def_readonly("stiffness", &ContactSpec::stiffness)
      .def_readonly("stiffness_sharpness", &ContactSpec::stiffness_sharpness)
      .def_readonly("damping", &ContactSpec::damping)
      .def_readonly("damping_sharpness", &ContactSpec::damping_sharpness);
  py::class_<QuadrupedModel, ModelBase, std::shared_ptr<QuadrupedModel>>(m, "QuadrupedModel")
      .def(py::init([](const std::vector<int>& parents, const std::vector<std::string>& types,
                       const std::vector<Eigen::Vector3d>& axes,
                       const std::vector<Eigen::Matrix3d>& rotations,
                       const std::vector<Eigen::Vector3d>& translations,
                       const std::vector<double>& masses,
                       const std::vector<Eigen::Vector3d>& coms,
                       const std::vector<Eigen::Matrix3d>& inertias,
                       const std::vector<int>& foot_joints,
                       const std::vector<Eigen::Vector3d>& foot_offsets, double foot_radius,
                       double gravity, const ContactSpec& contact) {
             const size_t n = parents.size();
             if (types.size() != n || axes.size() != n || rotations.size() != n ||
                 translations.size() != n || masses.size() != n || coms.size() != n ||
                 inertias.size() != n)
               throw std::invalid_argument("QuadrupedModel: one entry per joint in every list");
             if (foot_joints.size() != foot_offsets.size())
               throw std::invalid_argument("QuadrupedModel: one offset per foot joint");
             std::vector<JointSpec> joints;
             for (size_t i = 0; i < n; ++i)
               joints.push_back({parents[i], types[i], axes[i], rotations[i], translations[i],
                                 masses[i], coms[i], inertias[i]});
             std::vector<std::pair<int, Eigen::Vector3d>> feet;
             for (size_t i = 0; i < foot_joints.size(); ++i)
               feet.emplace_back(foot_joints[i], foot_offsets[i]);
             return std::make_shared<QuadrupedModel>(joints, feet, foot_radius, gravity, contact);
           }),
           py::arg("parents"), py::arg("types"), py::arg("axes"), py::arg("rotations"),
           py::arg("translations"), py::arg("masses"), py::arg("coms"), py::arg("inertias"),
           py::arg("foot_joints"), py::arg("foot_offsets"), py::arg("foot_radius"),
           py::arg("gravity"), py::arg("contact"))
      .def_property("contact", &QuadrupedModel::contact, &QuadrupedModel::set_contact)
      .def_property_readonly("ground_normal", &QuadrupedModel::ground_normal)
      .def_property_readonly("ground_offsets", &QuadrupedModel::ground_offsets)
      .def_property_readonly("mass", &QuadrupedModel::mass)
      .def_property_readonly("feet", &QuadrupedModel::feet)
      .def(
          "set_ground",
          [](QuadrupedModel& self, const Eigen::Vector3d& normal, const py::object& offsets) {
            self.set_ground(normal, py::isinstance<py::float_>(offsets) ||
                                            py::isinstance<py::int_>(offsets)
                                        ? VectorXd::Constant(1, offsets.cast<double>())
                                        : offsets.cast<VectorXd>());
          },
          py::arg("normal"), py::arg("offsets"),
          "The ground the contact model sees: normal . p = offset under each foot (one "
          "offset: one plane).")
      .def(
          "contact_forces",
          [](const QuadrupedModel& self, const VectorXd& x, bool derivatives) -> py::object {
            ModelData& data = self.caller_data();
            if (!derivatives) return py::cast(self.contact_forces(data, x, nullptr));
            MatrixXd dF;
            MatrixXd F = self.contact_forces(data, x, &dF);
            return py::make_tuple(F, dF);
          },
          py::arg("x"), py::arg("derivatives") = false,
          "Foot forces (world, one row per foot); with derivatives also d vec(F)/dx.")
      .def(
          "foot_positions",
          [](const QuadrupedModel& self, const VectorXd& x) {
            return self.foot_positions(self.caller_data(), x);
          },
          py::arg("x"))
      .def("configuration", &QuadrupedModel::configuration, py::arg("x"),
           "Pinocchio's (q, v) of a state (quaternion x, y, z, w).");

  m.def(
      "ballbot_flow",
      [](const VectorXd& p, const VectorXd& x, const VectorXd& u) {
        const BallbotModel model(p);
        return model.flow_dyn(*model.create_data(), x, u);
      },
      py::arg("p"), py::arg("x"), py::arg("u"));
  m.def(
      "ballbot_jacobian",
      [](const VectorXd& p, const VectorXd& x, const VectorXd& u) {
        const BallbotModel model(p);
        MatrixXd A, B;
        model.jacobian_dyn(*model.create_data(), x, u, A, B);
        return std::make_pair(A, B);
      },
      py::arg("p"), py::arg("x"), py::arg("u"));
  m.def("dare", [](const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                   const MatrixXd& R) { return dare(A, B, Q, R); },
        py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"),
        "P of the discrete algebraic Riccati equation (structure-preserving doubling).");

  py::class_<SolverIface>(m, "Solver")
      .def(py::init(&make_solver), py::arg("model"), py::arg("horizon"), py::arg("dt"),
           py::arg("integrator"), py::arg("substeps") = 1, py::arg("fixed_size") = true)
      .def_property_readonly("nx", &SolverIface::nx)
      .def_property_readonly("nu", &SolverIface::nu)
      .def_property_readonly("horizon", &SolverIface::horizon)
      .def_property_readonly("dt", &SolverIface::dt)
      .def("set_weights", &SolverIface::set_weights, py::arg("Q"), py::arg("R"), py::arg("H"))
      .def("set_reference", &SolverIface::set_reference, py::arg("x_ref"), py::arg("u_ref"))
      .def("set_angles", &SolverIface::set_angles, py::arg("mask"))
      .def("set_waypoints", &SolverIface::set_waypoints, py::arg("waypoints"))
      .def("set_state_bounds", &SolverIface::set_state_bounds, py::arg("lower"),
           py::arg("upper"), py::arg("weight"))
      .def("set_input_bounds", &SolverIface::set_input_bounds, py::arg("lower"),
           py::arg("upper"), py::arg("weight"))
      .def("set_clamp", &SolverIface::set_clamp, py::arg("lower"), py::arg("upper"))
      .def("set_soft_gain", &SolverIface::set_soft_gain, py::arg("initial"), py::arg("growth"),
           py::arg("max"))
      .def("set_options", &SolverIface::set_options, py::arg("max_iterations"),
           py::arg("tolerance"), py::arg("max_line_search"), py::arg("alpha_decay"))
      .def("set_trajectory", &SolverIface::set_trajectory, py::arg("states"), py::arg("inputs"),
           py::arg("gains"))
      .def_property_readonly("states", &SolverIface::states)
      .def_property_readonly("inputs", &SolverIface::inputs)
      .def_property_readonly("gains", &SolverIface::gains)
      .def_property_readonly("defects", &SolverIface::defects)
      .def("solve_ilqr", [](SolverIface& s, const VectorXd& x0) { return info_dict(s.solve_ilqr(x0)); })
      .def("solve_gnms", [](SolverIface& s, const VectorXd& x0) { return info_dict(s.solve_gnms(x0)); })
      .def("rti", [](SolverIface& s, const VectorXd& x0) { return info_dict(s.rti(x0)); })
      .def("prepare", &SolverIface::prepare)
      .def("shift", &SolverIface::shift, py::arg("nodes"))
      .def("policy", &SolverIface::policy, py::arg("node"), py::arg("x"))
      .def("predict", &SolverIface::predict, py::arg("x0"), py::arg("duration"))
      .def("step", &SolverIface::step, py::arg("x"), py::arg("u"))
      .def("lqr", &SolverIface::lqr, py::arg("x"), py::arg("u"), py::arg("Q"), py::arg("R"))
      .def("cost", &SolverIface::cost, py::arg("states"), py::arg("inputs"))
      .def("rollout", &SolverIface::rollout, py::arg("x0"))
      .def("set_threads", &SolverIface::set_threads, py::arg("threads"),
           "Threads for the sensitivities and the cost (OpenMP).")
      .def("set_node_linearization", &SolverIface::set_node_linearization, py::arg("on"),
           "Sensitivities from one linearization per node instead of one per substep.");
}
