#include <receptune/registry.hpp>

#include <algorithm>
#include <cctype>

#include <receptune/controller.hpp>
#include <receptune/optimizer.hpp>

#include "plugin_controller.hpp"

namespace receptune {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
}  // namespace

template <class T>
void Registry<T>::add(const std::string& name, const std::string& description, Factory make,
                      const std::string& origin) {
  if (name.empty()) throw Error("cannot register a " + kind_ + " with an empty name");
  if (const Entry* e = find(name))
    throw Error(kind_ + " '" + name + "' is already registered (by " + e->origin + ")");
  entries_.push_back(Entry{name, description, origin, std::move(make)});
}

template <class T>
const typename Registry<T>::Entry* Registry<T>::find(const std::string& name) const {
  const std::string key = lower(name);
  for (const Entry& e : entries_)
    if (lower(e.name) == key) return &e;
  return nullptr;
}

template <class T>
bool Registry<T>::contains(const std::string& name) const {
  return find(name) != nullptr;
}

template <class T>
std::unique_ptr<T> Registry<T>::create(const std::string& name) const {
  if (const Entry* e = find(name)) return e->make();
  std::string known;
  for (const Entry& e : entries_) known += (known.empty() ? "" : ", ") + e.name;
  throw Error("unknown " + kind_ + " '" + name + "' (known: " + (known.empty() ? "none" : known) + ")");
}

template <class T>
void Registry<T>::remove_origin(const std::string& origin) {
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                [&](const Entry& e) { return e.origin == origin; }),
                 entries_.end());
}

template <class T>
bool Registry<T>::remove(const std::string& name) {
  const Entry* e = find(name);
  if (!e) return false;
  entries_.erase(entries_.begin() + (e - entries_.data()));
  return true;
}

// Controllers take options after a colon, "PIDF:N=10" (Controller::configure); the base name is
// looked up, the options applied to the new object.
template <>
bool Registry<Controller>::contains(const std::string& name) const {
  return find(name.substr(0, name.find(':'))) != nullptr;
}

template <>
std::unique_ptr<Controller> Registry<Controller>::create(const std::string& name) const {
  const std::size_t colon = name.find(':');
  if (const Entry* e = find(name.substr(0, colon))) {
    std::unique_ptr<Controller> c = e->make();
    // A plugin's structure is called through a guard (plugin_controller.hpp).
    if (e->origin != "built-in") c = detail::guard_plugin_controller(std::move(c), e->origin);
    if (colon != std::string::npos) c->configure(name.substr(colon + 1));
    return c;
  }
  std::string known;
  for (const Entry& e : entries_) known += (known.empty() ? "" : ", ") + e.name;
  throw Error("unknown " + kind_ + " '" + name + "' (known: " + (known.empty() ? "none" : known) + ")");
}

template class Registry<Controller>;
template class Registry<Optimizer>;

Registry<Controller>& controller_registry() {
  static Registry<Controller> r("controller");
  return r;
}
Registry<Optimizer>& optimizer_registry() {
  static Registry<Optimizer> r("optimizer");
  return r;
}

namespace detail {
bool& opening_plugin() {
  static bool opening = false;
  return opening;
}
std::vector<std::string>& refused_static_registrations() {
  static std::vector<std::string> names;
  return names;
}
}  // namespace detail

}  // namespace receptune
