// A fake of ros2_control's controller_manager for gac's replay test (tests/test_glue_ros2.py): the non-inline
// members of the stubbed controller_interface/rclcpp_lifecycle declarations, a fake hardware component exporting
// the states and commands, and the loop of controller_manager/src/ros2_control_node.cpp (read -> update -> write
// every period) over recorded states. Linked with the generated ros2_control_controller.cpp and the library.
//
// Environment:
//   GAC_FAKE_STATES   rows of doubles: q[NQ] qdot[NQ] ft[6] (the F/T sensor's force.x .. torque.z)
//   GAC_FAKE_NQ       NQ
//   GAC_FAKE_JOINTS   the hardware's joint names, comma-separated; GAC_FAKE_SENSOR the sensor's name
//   GAC_FAKE_RATE     the controller_manager's update_rate (Hz)
//   GAC_FAKE_PARAMS   the controller's parameters (lines "name bool|double|string|doubles|strings value..."),
//                     passed as NodeOptions parameter overrides, as the controller_manager passes its YAML
//   GAC_FAKE_TORQUES  output: the effort commands after each write(), NQ doubles per cycle
//   GAC_FAKE_CALLS    output: the lifecycle calls and their results, the interfaces claimed, and the
//                     commands after on_deactivate
//   GAC_FAKE_LOCK_COMMAND_AT   optional cycle k: another thread holds the first effort command's handle during
//                     update() of cycle k (so set_value fails, as when the hardware holds it)
//   GAC_FAKE_LOCK_STATE_AT optional cycle k: another thread holds the first joint's position state handle during
//                     update() of cycle k (so get_optional gives std::nullopt: a value the hardware is writing)
//   GAC_FAKE_READ_PARAMS optional comma-separated parameter names: after on_init, each is read through
//                     get_parameter, which throws ParameterNotDeclaredException for one the controller did not
//                     declare (as rclcpp does): "declared NAME" or "undeclared NAME" in GAC_FAKE_CALLS
// The controller is created through the plugin registry of PLUGINLIB_EXPORT_CLASS, as the real one is.
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "controller_interface/controller_interface.hpp"
#include "pluginlib/class_list_macros.hpp"

// ------------------------------------------------------------------ rclcpp_lifecycle::LifecycleNode
namespace rclcpp_lifecycle {
LifecycleNode::LifecycleNode(const std::string& node_name, const std::string& namespace_,
                             const rclcpp::NodeOptions& options, bool enable_communication_interface)
    : name_(node_name), namespace_(namespace_), options_(options),
      state_(lifecycle_msgs::msg::State::PRIMARY_STATE_UNCONFIGURED, "unconfigured") {
  (void)enable_communication_interface;
}
LifecycleNode::~LifecycleNode() = default;
const char* LifecycleNode::get_name() const { return name_.c_str(); }
const char* LifecycleNode::get_namespace() const { return namespace_.c_str(); }
rclcpp::Logger LifecycleNode::get_logger() const { return rclcpp::get_logger(name_); }
const rclcpp::ParameterValue& LifecycleNode::declare_parameter(const std::string& name,
                                                                const rclcpp::ParameterValue& default_value,
                                                                const rcl_interfaces::msg::ParameterDescriptor&,
                                                                bool ignore_override) {
  if (parameters_.count(name)) throw rclcpp::exceptions::ParameterAlreadyDeclaredException(name);
  rclcpp::ParameterValue value = default_value;
  if (!ignore_override)
    for (const auto& p : options_.parameter_overrides())
      if (p.get_name() == name) {
        if (p.get_type() != default_value.get_type())
          throw rclcpp::exceptions::InvalidParameterTypeException(name, "the override is of another type");
        value = p.get_parameter_value();
      }
  parameters_[name] = rclcpp::Parameter(name, value);
  return parameters_[name].get_parameter_value();
}
bool LifecycleNode::has_parameter(const std::string& name) const { return parameters_.count(name) != 0; }
rclcpp::Parameter LifecycleNode::get_parameter(const std::string& name) const {
  auto it = parameters_.find(name);
  if (it == parameters_.end()) throw rclcpp::exceptions::ParameterNotDeclaredException(name);
  return it->second;
}
bool LifecycleNode::get_parameter(const std::string& name, rclcpp::Parameter& parameter) const {
  auto it = parameters_.find(name);
  if (it == parameters_.end()) return false;
  parameter = it->second;
  return true;
}
const State& LifecycleNode::get_current_state() const { return state_; }
void LifecycleNode::stub_set_state(const State& state) { state_ = state; }
}  // namespace rclcpp_lifecycle

// ------------------------------------------------------------------ controller_interface (controller_interface_base.cpp)
namespace controller_interface {
struct ControllerInterfaceBase::ControllerInterfaceBaseImpl {
  ControllerInterfaceParams params;
  std::shared_ptr<rclcpp_lifecycle::LifecycleNode> node;
  bool is_async = false;
};
ControllerInterfaceBase::ControllerInterfaceBase() : impl_(std::make_unique<ControllerInterfaceBaseImpl>()) {}
ControllerInterfaceBase::~ControllerInterfaceBase() = default;
void ControllerInterfaceBase::assign_interfaces(std::vector<hardware_interface::LoanedCommandInterface>&& c,
                                                std::vector<hardware_interface::LoanedStateInterface>&& s) {
  command_interfaces_ = std::move(c);
  state_interfaces_ = std::move(s);
}
void ControllerInterfaceBase::release_interfaces() {
  command_interfaces_.clear();
  state_interfaces_.clear();
}
return_type ControllerInterfaceBase::init(const ControllerInterfaceParams& params) {  // as the real init(params)
  impl_->params = params;
  impl_->node = std::make_shared<rclcpp_lifecycle::LifecycleNode>(params.controller_name, params.node_namespace,
                                                                  params.node_options, false);
  try {
    auto_declare<int>("update_rate", static_cast<int>(params.controller_manager_update_rate));
    auto_declare<bool>("is_async", false);
    auto_declare<int>("thread_priority", -100);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "Exception thrown during init stage with message: %s \n", e.what());
    return return_type::ERROR;
  }
  return on_init() == CallbackReturn::SUCCESS ? return_type::OK : return_type::ERROR;
}
const rclcpp_lifecycle::State& ControllerInterfaceBase::configure() {  // the real configure()'s update rate rule
  auto& params = impl_->params;
  const auto update_rate = get_node()->get_parameter("update_rate").as_int();
  if (update_rate > 0 && params.controller_manager_update_rate > 0 &&
      static_cast<unsigned int>(update_rate) <= params.controller_manager_update_rate)
    params.update_rate = static_cast<unsigned int>(update_rate);
  impl_->is_async = get_node()->get_parameter("is_async").as_bool();
  const auto r = on_configure(get_lifecycle_state());
  impl_->node->stub_set_state(r == CallbackReturn::SUCCESS
                                  ? rclcpp_lifecycle::State(lifecycle_msgs::msg::State::PRIMARY_STATE_INACTIVE, "inactive")
                                  : get_lifecycle_state());
  return get_lifecycle_state();
}
std::shared_ptr<rclcpp_lifecycle::LifecycleNode> ControllerInterfaceBase::get_node() { return impl_->node; }
std::shared_ptr<const rclcpp_lifecycle::LifecycleNode> ControllerInterfaceBase::get_node() const { return impl_->node; }
const rclcpp_lifecycle::State& ControllerInterfaceBase::get_lifecycle_state() const {
  return impl_->node->get_current_state();
}
uint8_t ControllerInterfaceBase::get_lifecycle_id() const { return get_lifecycle_state().id(); }
unsigned int ControllerInterfaceBase::get_update_rate() const { return impl_->params.update_rate; }
bool ControllerInterfaceBase::is_async() const { return impl_->is_async; }
const std::string& ControllerInterfaceBase::get_robot_description() const { return impl_->params.robot_description; }
std::string ControllerInterfaceBase::get_name() const { return impl_->node->get_name(); }

ControllerInterface::ControllerInterface() : ControllerInterfaceBase() {}
bool ControllerInterface::is_chainable() const { return false; }
std::vector<hardware_interface::StateInterface::ConstSharedPtr> ControllerInterface::export_state_interfaces() {
  return {};
}
std::vector<hardware_interface::CommandInterface::SharedPtr> ControllerInterface::export_reference_interfaces() {
  return {};
}
bool ControllerInterface::set_chained_mode(bool) { return false; }
bool ControllerInterface::is_in_chained_mode() const { return false; }
}  // namespace controller_interface

// ------------------------------------------------------------------ the fake controller manager
namespace {
std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

const char* env(const char* name) {
  const char* v = std::getenv(name);
  if (!v) {
    std::fprintf(stderr, "fake controller manager: %s not set\n", name);
    std::exit(2);
  }
  return v;
}

std::vector<rclcpp::Parameter> read_params(const char* path) {
  std::vector<rclcpp::Parameter> out;
  if (!path) return out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string name, type;
    if (!(ss >> name >> type)) continue;
    if (type == "bool") {
      std::string v;
      ss >> v;
      out.emplace_back(name, rclcpp::ParameterValue(v == "true"));
    } else if (type == "double") {
      double v;
      ss >> v;
      out.emplace_back(name, rclcpp::ParameterValue(v));
    } else if (type == "int") {
      int64_t v;
      ss >> v;
      out.emplace_back(name, rclcpp::ParameterValue(v));
    } else if (type == "string") {
      std::string v;
      std::getline(ss >> std::ws, v);
      out.emplace_back(name, rclcpp::ParameterValue(v));
    } else if (type == "doubles") {
      std::vector<double> v;
      double x;
      while (ss >> x) v.push_back(x);
      out.emplace_back(name, rclcpp::ParameterValue(v));
    } else if (type == "strings") {
      std::vector<std::string> v;
      std::string x;
      while (ss >> x) v.push_back(x);
      out.emplace_back(name, rclcpp::ParameterValue(v));
    }
  }
  return out;
}

const char* result(controller_interface::CallbackReturn r) {
  return r == controller_interface::CallbackReturn::SUCCESS ? "SUCCESS"
         : r == controller_interface::CallbackReturn::FAILURE ? "FAILURE"
                                                               : "ERROR";
}

/* another thread holding a handle's mutex (the hardware writing it) while the controller runs */
class Holder {
 public:
  explicit Holder(std::shared_mutex& m) : thread_([this, &m] {
      std::unique_lock<std::shared_mutex> lock(m);
      {
        std::lock_guard<std::mutex> g(mu_);
        held_ = true;
      }
      cv_.notify_all();
      std::unique_lock<std::mutex> g(mu_);
      cv_.wait(g, [this] { return release_; });
    }) {
    std::unique_lock<std::mutex> g(mu_);
    cv_.wait(g, [this] { return held_; });
  }
  ~Holder() {
    {
      std::lock_guard<std::mutex> g(mu_);
      release_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool held_ = false, release_ = false;
  std::thread thread_;
};
}  // namespace

int main() {
  using controller_interface::CallbackReturn;
  using controller_interface::return_type;
  const int nq = std::atoi(env("GAC_FAKE_NQ"));
  const unsigned int rate = static_cast<unsigned int>(std::atoi(env("GAC_FAKE_RATE")));
  const std::vector<std::string> joints = split(env("GAC_FAKE_JOINTS"), ',');
  const std::string sensor = env("GAC_FAKE_SENSOR");
  const int row = 2 * nq + 6;
  std::vector<double> rows;
  {
    FILE* f = std::fopen(env("GAC_FAKE_STATES"), "rb");
    if (!f) return 2;
    std::vector<double> buf(static_cast<size_t>(row));
    while (std::fread(buf.data(), sizeof(double), buf.size(), f) == buf.size()) rows.insert(rows.end(), buf.begin(), buf.end());
    std::fclose(f);
  }
  const size_t n = rows.size() / static_cast<size_t>(row);
  FILE* calls = std::fopen(env("GAC_FAKE_CALLS"), "w");
  FILE* torques = std::fopen(env("GAC_FAKE_TORQUES"), "wb");
  if (!calls || !torques || n == 0) return 2;
  const char* lock_at_env = std::getenv("GAC_FAKE_LOCK_COMMAND_AT");
  const long long lock_at = lock_at_env ? std::atoll(lock_at_env) : -1;
  const char* lock_state_env = std::getenv("GAC_FAKE_LOCK_STATE_AT");
  const long long lock_state_at = lock_state_env ? std::atoll(lock_state_env) : -1;

  // the hardware component: what it exports
  std::map<std::string, hardware_interface::StateInterface::SharedPtr> hw_states;
  std::map<std::string, hardware_interface::CommandInterface::SharedPtr> hw_commands;
  for (const auto& j : joints) {
    for (const char* i : {"position", "velocity"})
      hw_states[j + "/" + i] = std::make_shared<hardware_interface::StateInterface>(j, i);
    hw_commands[j + "/effort"] = std::make_shared<hardware_interface::CommandInterface>(j, "effort");
  }
  const char* axes[6] = {"force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"};
  for (const char* a : axes) hw_states[sensor + "/" + a] = std::make_shared<hardware_interface::StateInterface>(sensor, a);
  auto hw_read = [&](size_t k) {  // the hardware's read(): the recorded state of cycle k into its state interfaces
    const double* r = rows.data() + static_cast<size_t>(row) * k;
    for (int i = 0; i < nq; ++i) {
      if (!hw_states[joints[i] + "/position"]->set_value(r[i]) || !hw_states[joints[i] + "/velocity"]->set_value(r[nq + i]))
        std::exit(3);
    }
    for (int a = 0; a < 6; ++a)
      if (!hw_states[sensor + "/" + axes[a]]->set_value(r[2 * nq + a])) std::exit(3);
  };
  auto hw_write = [&]() {  // the hardware's write(): what the controller commanded
    std::vector<double> cmd(static_cast<size_t>(nq));
    for (int i = 0; i < nq; ++i) {
      const auto v = hw_commands[joints[i] + "/effort"]->get_optional();
      cmd[static_cast<size_t>(i)] = v.has_value() ? *v : NAN;
    }
    std::fwrite(cmd.data(), sizeof(double), cmd.size(), torques);
    return cmd;
  };

  // load: the plugin by its class name, as the controller_manager's pluginlib ClassLoader does
  auto& factories = class_loader::impl::stub_factories<controller_interface::ControllerInterface>();
  if (factories.size() != 1) {
    std::fprintf(calls, "plugins %zu\n", factories.size());
    return 4;
  }
  std::fprintf(calls, "plugin %s\n", factories.begin()->first.c_str());
  std::unique_ptr<controller_interface::ControllerInterface> controller(factories.begin()->second());

  controller_interface::ControllerInterfaceParams params;
  params.controller_name = "gac_controller";
  params.update_rate = rate;
  params.controller_manager_update_rate = rate;
  params.node_options.parameter_overrides(read_params(std::getenv("GAC_FAKE_PARAMS")));
  const return_type init = controller->init(params);
  std::fprintf(calls, "init %s\n", init == return_type::OK ? "OK" : "ERROR");
  if (init != return_type::OK) return 5;
  if (const char* names = std::getenv("GAC_FAKE_READ_PARAMS")) {
    for (const auto& name : split(names, ',')) {
      try {
        (void)controller->get_node()->get_parameter(name);
        std::fprintf(calls, "declared %s\n", name.c_str());
      } catch (const rclcpp::exceptions::ParameterNotDeclaredException&) {
        std::fprintf(calls, "undeclared %s\n", name.c_str());
      }
    }
  }
  const auto& configured = controller->configure();
  std::fprintf(calls, "configure %s\n", configured.label().c_str());
  if (configured.id() != lifecycle_msgs::msg::State::PRIMARY_STATE_INACTIVE) {
    std::fclose(calls);
    return 6;
  }

  // claim the interfaces the controller asks for (INDIVIDUAL: in its order), as the resource manager does
  const auto ci = controller->command_interface_configuration();
  const auto si = controller->state_interface_configuration();
  if (ci.type != controller_interface::interface_configuration_type::INDIVIDUAL ||
      si.type != controller_interface::interface_configuration_type::INDIVIDUAL)
    return 7;
  std::vector<hardware_interface::LoanedCommandInterface> loaned_c;
  std::vector<hardware_interface::LoanedStateInterface> loaned_s;
  for (const auto& name : ci.names) {
    if (!hw_commands.count(name)) {
      std::fprintf(calls, "missing command %s\n", name.c_str());
      return 8;
    }
    std::fprintf(calls, "command %s\n", name.c_str());
    loaned_c.emplace_back(hw_commands[name]);
  }
  for (const auto& name : si.names) {
    if (!hw_states.count(name)) {
      std::fprintf(calls, "missing state %s\n", name.c_str());
      return 8;
    }
    std::fprintf(calls, "state %s\n", name.c_str());
    loaned_s.emplace_back(hw_states[name]);
  }
  controller->assign_interfaces(std::move(loaned_c), std::move(loaned_s));

  // activate (the CM's read() of the first cycle has happened: the hardware's first state is there)
  hw_read(0);
  const auto activated = controller->on_activate(controller->get_lifecycle_state());
  std::fprintf(calls, "activate %s\n", result(activated));
  if (activated != CallbackReturn::SUCCESS) return 9;
  controller->get_node()->stub_set_state(rclcpp_lifecycle::State(lifecycle_msgs::msg::State::PRIMARY_STATE_ACTIVE, "active"));

  // the loop of ros2_control_node.cpp: read -> update -> write, every period
  const int64_t period_ns = 1000000000LL / rate;
  const rclcpp::Duration period = rclcpp::Duration::from_nanoseconds(period_ns);
  size_t k = 0;
  for (; k < n; ++k) {
    hw_read(k);
    return_type r;
    if (static_cast<long long>(k) == lock_at) {
      Holder hold(hw_commands[joints[0] + "/effort"]->get_mutex());
      r = controller->update(rclcpp::Time(static_cast<int64_t>(k) * period_ns), period);
    } else if (static_cast<long long>(k) == lock_state_at) {
      Holder hold(hw_states[joints[0] + "/position"]->get_mutex());
      r = controller->update(rclcpp::Time(static_cast<int64_t>(k) * period_ns), period);
    } else {
      r = controller->update(rclcpp::Time(static_cast<int64_t>(k) * period_ns), period);
    }
    hw_write();
    if (r != return_type::OK) {  // the controller_manager deactivates a controller whose update fails
      std::fprintf(calls, "update ERROR at %zu\n", k);
      break;
    }
  }
  std::fprintf(calls, "cycles %zu\n", k < n ? k + 1 : n);
  const auto deactivated = controller->on_deactivate(controller->get_lifecycle_state());
  std::fprintf(calls, "deactivate %s\n", result(deactivated));
  {
    std::fprintf(calls, "after deactivate");
    for (int i = 0; i < nq; ++i) {
      const auto v = hw_commands[joints[i] + "/effort"]->get_optional();
      std::fprintf(calls, " %.17g", v.has_value() ? *v : NAN);
    }
    std::fprintf(calls, "\n");
  }
  controller->get_node()->stub_set_state(rclcpp_lifecycle::State(lifecycle_msgs::msg::State::PRIMARY_STATE_INACTIVE, "inactive"));
  const auto cleaned = controller->on_cleanup(controller->get_lifecycle_state());
  std::fprintf(calls, "cleanup %s\n", result(cleaned));
  controller->release_interfaces();
  controller.reset();
  std::fclose(torques);
  std::fclose(calls);
  return 0;
}
