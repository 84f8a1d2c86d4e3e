// Entry point of receptune_optimizer_module, the shared module of the built-in optimizers that
// link heavy libraries (lazy_optimizers.cpp registers them and opens this module on first use).
#include <string>

#include "ipopt_optimizer.hpp"
#include "pagmo_optimizer.hpp"

/// A new optimizer of that name, owned by the caller; null for a name this module does not have.
extern "C" __attribute__((visibility("default"))) receptune::Optimizer* receptune_module_make_optimizer(
    const char* name) {
  const std::string n = name ? name : "";
  if (n == "ipopt") return new receptune::IpoptOptimizer();
#ifdef RECEPTUNE_HAVE_PAGMO
  if (n == "pagmo") return new receptune::PagmoOptimizer();
#endif
  return nullptr;
}
