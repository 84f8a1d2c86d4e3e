#pragma once
// Internal: the controller structures that plugins register reach the framework through this
// guard (Registry<Controller>::create). A plugin's code is not trusted to keep the controller
// contract: an exception of any type from it becomes one receptune::Error naming the structure
// and its library (never std::terminate or an "internal error"), and values the framework cannot
// use -- a non-finite C(s) at s != 0, a non-finite |L(j inf)|, a search box of the wrong size,
// not finite or inverted, a negative integrator count -- are refused with the value.
#include <memory>
#include <string>

#include <receptune/controller.hpp>

namespace receptune::detail {

std::unique_ptr<Controller> guard_plugin_controller(std::unique_ptr<Controller> inner, const std::string& origin);

}  // namespace receptune::detail
