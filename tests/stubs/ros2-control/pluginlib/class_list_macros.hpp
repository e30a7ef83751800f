// STUB of pluginlib (https://github.com/ros/pluginlib) and class_loader (https://github.com/ros/class_loader) for
// gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: pluginlib/include/pluginlib/class_list_macros.hpp of pluginlib, branch rolling, commit
// 743972e88335aa6181ad694f7fb37814ed66e8d6 (2024-03-28), BSD-3-Clause: PLUGINLIB_EXPORT_CLASS(class_type,
// base_class_type) is CLASS_LOADER_REGISTER_CLASS(class_type, base_class_type); and
// include/class_loader/register_macro.hpp + class_loader_core.hpp of class_loader, branch rolling, commit
// 8bad929bd8b2777b8d2b6eff7227b2c5f325b11d, BSD-3-Clause: a static ProxyExec object whose constructor calls
// class_loader::impl::registerPlugin<Derived, Base>(#Derived, #Base), whose factory does `new Derived` (so an
// abstract class, e.g. one without on_init(), fails to compile). Here the factories are kept in a registry the
// test's fake controller manager creates the controller from, by the class name, as the real one does.
#pragma once
#include <functional>
#include <map>
#include <string>

namespace class_loader {
namespace impl {
template <typename Base>
std::map<std::string, std::function<Base*()>>& stub_factories() {
  static std::map<std::string, std::function<Base*()>> factories;
  return factories;
}
template <typename Derived, typename Base>
void registerPlugin(const std::string& class_name, const std::string& base_class_name) {
  (void)base_class_name;
  stub_factories<Base>()[class_name] = []() -> Base* { return new Derived; };
}
}  // namespace impl
}  // namespace class_loader

#define CLASS_LOADER_REGISTER_CLASS_INTERNAL_WITH_MESSAGE(Derived, Base, UniqueID, Message) \
  namespace {                                                                              \
  struct ProxyExec##UniqueID {                                                             \
    typedef Derived _derived;                                                              \
    typedef Base _base;                                                                    \
    ProxyExec##UniqueID() { class_loader::impl::registerPlugin<_derived, _base>(#Derived, #Base); } \
  };                                                                                       \
  static ProxyExec##UniqueID g_register_plugin_##UniqueID;                                 \
  }  // namespace
#define CLASS_LOADER_REGISTER_CLASS_INTERNAL_HOP1_WITH_MESSAGE(Derived, Base, UniqueID, Message) \
  CLASS_LOADER_REGISTER_CLASS_INTERNAL_WITH_MESSAGE(Derived, Base, UniqueID, Message)
#define CLASS_LOADER_REGISTER_CLASS_WITH_MESSAGE(Derived, Base, Message) \
  CLASS_LOADER_REGISTER_CLASS_INTERNAL_HOP1_WITH_MESSAGE(Derived, Base, __COUNTER__, Message)
#define CLASS_LOADER_REGISTER_CLASS(Derived, Base) CLASS_LOADER_REGISTER_CLASS_WITH_MESSAGE(Derived, Base, "")

#define PLUGINLIB_EXPORT_CLASS(class_type, base_class_type) CLASS_LOADER_REGISTER_CLASS(class_type, base_class_type)
