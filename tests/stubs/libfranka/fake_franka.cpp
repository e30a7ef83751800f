// A fake of libfranka for gac's replay test (tests/test_glue.py): the stubbed declarations of franka/*.h
// implemented over recorded states. GAC_FAKE_STATES: a binary file of rows of 166 doubles
//   q[7] dq[7] O_T_EE[16] F_T_EE[16] EE_T_K[16] O_F_ext_hat_K[6] J[42] M[49] g[7]   (matrices column-major)
// Robot::readOnce() gives row 0, Robot::control() calls the callback once per row and writes what it returned
// (7 doubles and motion_finished as a double per row) to GAC_FAKE_TORQUES, and the arguments of control() and
// the other calls to GAC_FAKE_CALLS. The model's zeroJacobian/mass/gravity are the current row's.
#include <franka/exception.h>
#include <franka/model.h>
#include <franka/robot.h>

#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

namespace {
constexpr int kRow = 166;
std::vector<double> rows;
size_t current = 0;
FILE* calls = nullptr;

const double* row() { return rows.data() + kRow * current; }

franka::RobotState state_of(size_t k) {
  franka::RobotState s;
  const double* r = rows.data() + kRow * k;
  for (int i = 0; i < 7; ++i) s.q[i] = r[i], s.dq[i] = r[7 + i];
  for (int i = 0; i < 16; ++i) s.O_T_EE[i] = r[14 + i], s.F_T_EE[i] = r[30 + i], s.EE_T_K[i] = r[46 + i];
  for (int i = 0; i < 16; ++i) s.F_T_NE[i] = (i % 5 == 0) ? 1.0 : 0.0, s.NE_T_EE[i] = s.F_T_EE[i];
  for (int i = 0; i < 6; ++i) s.O_F_ext_hat_K[i] = r[62 + i];
  s.robot_mode = franka::RobotMode::kIdle;
  s.control_command_success_rate = 1.0;
  s.time = franka::Duration(static_cast<uint64_t>(k));
  return s;
}
}  // namespace

namespace franka {
class RobotModelBase {};
class Robot::Impl {};

Duration::Duration() noexcept : duration_(0) {}
Duration::Duration(uint64_t milliseconds) noexcept : duration_(milliseconds) {}
double Duration::toSec() const noexcept { return static_cast<double>(duration_.count()) / 1e3; }
uint64_t Duration::toMSec() const noexcept { return duration_.count(); }
Errors::Errors() = default;
Errors::Errors(const Errors& other) = default;
Errors& Errors::operator=(Errors other) {
  errors_ = other.errors_;
  return *this;
}
Errors::operator bool() const noexcept { return false; }
Errors::operator std::string() const { return "[]"; }
ControlException::ControlException(const std::string& what, std::vector<Record> log) noexcept
    : Exception(what), log(std::move(log)) {}
Torques::Torques(const std::array<double, 7>& torques) noexcept : tau_J(torques) {}

Model::Model(const std::string&) {}
Model::~Model() noexcept = default;
std::array<double, 42> Model::zeroJacobian(Frame frame, const franka::RobotState&) const {
  if (frame != Frame::kEndEffector) throw ModelException("the fake model only knows kEndEffector");
  std::array<double, 42> J{};
  for (int i = 0; i < 42; ++i) J[i] = row()[68 + i];
  return J;
}
std::array<double, 49> Model::mass(const franka::RobotState&) const noexcept {
  std::array<double, 49> M{};
  for (int i = 0; i < 49; ++i) M[i] = row()[110 + i];
  return M;
}
std::array<double, 7> Model::gravity(const franka::RobotState&) const noexcept {
  std::array<double, 7> g{};
  for (int i = 0; i < 7; ++i) g[i] = row()[159 + i];
  return g;
}

Robot::Robot(const std::string& address, RealtimeConfig, size_t) {
  const char* path = std::getenv("GAC_FAKE_STATES");
  FILE* f = path ? std::fopen(path, "rb") : nullptr;
  if (!f) throw NetworkException("fake robot " + address + ": GAC_FAKE_STATES not readable");
  double buf[kRow];
  while (std::fread(buf, sizeof(double), kRow, f) == static_cast<size_t>(kRow)) rows.insert(rows.end(), buf, buf + kRow);
  std::fclose(f);
  const char* c = std::getenv("GAC_FAKE_CALLS");
  calls = c ? std::fopen(c, "w") : nullptr;
}
Robot::~Robot() noexcept {
  if (calls) std::fclose(calls);
}
RobotState Robot::readOnce() { return state_of(0); }
void Robot::setCollisionBehavior(const std::array<double, 7>& lt, const std::array<double, 7>& ut,
                                 const std::array<double, 6>& lf, const std::array<double, 6>& uf) {
  if (calls) std::fprintf(calls, "setCollisionBehavior %g %g %g %g\n", lt[0], ut[0], lf[0], uf[0]);
}
void Robot::setEE(const std::array<double, 16>&) {
  if (calls) std::fprintf(calls, "setEE\n");
}
Model Robot::loadModel() { return Model(std::string()); }
void Robot::control(std::function<Torques(const RobotState&, franka::Duration)> callback, bool limit_rate,
                    double cutoff_frequency) {
  if (calls) std::fprintf(calls, "control limit_rate=%d cutoff_frequency=%.17g\n", limit_rate ? 1 : 0, cutoff_frequency);
  const char* path = std::getenv("GAC_FAKE_TORQUES");
  FILE* out = path ? std::fopen(path, "wb") : nullptr;
  const size_t n = rows.size() / kRow;
  for (current = 0; current < n; ++current) {
    const Torques t = callback(state_of(current), Duration(current ? 1u : 0u));
    double rec[8];
    for (int i = 0; i < 7; ++i) rec[i] = t.tau_J[i];
    rec[7] = t.motion_finished ? 1.0 : 0.0;
    if (out) std::fwrite(rec, sizeof(double), 8, out);
    if (t.motion_finished) break;
  }
  if (out) std::fclose(out);
  current = 0;
}
}  // namespace franka
