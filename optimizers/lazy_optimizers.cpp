// The registry entries of the built-in optimizers that link heavy libraries: "ipopt" (Ipopt with
// MUMPS and MPI) and "pagmo" (pagmo2 with TBB and Boost.Serialization). Their code lives in the
// module receptune_optimizer_module (optimizer_module.cpp), installed beside libreceptune.so and
// opened on the first creation of one of them (builtin_module_symbol), so that a process that
// never uses them does not pay the dynamic linking and static initialisation of those libraries
// at start-up (about 15-20 ms of CPU per process). Listed like every built-in (origin "built-in").
#include <memory>
#include <string>

#include <receptune/error.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

namespace receptune {

namespace {

std::unique_ptr<Optimizer> from_module(const char* name) {
  using Make = Optimizer* (*)(const char*);
  // Resolved once (a failure throws and is retried at the next call).
  static const Make make =
      reinterpret_cast<Make>(builtin_module_symbol(RECEPTUNE_OPTIMIZER_MODULE, "receptune_module_make_optimizer"));
  std::unique_ptr<Optimizer> o(make(name));
  if (!o) throw Error(std::string("built-in module ") + RECEPTUNE_OPTIMIZER_MODULE + " has no optimizer '" + name + "'");
  return o;
}

const detail::AutoRegister register_ipopt(optimizer_registry(), "ipopt",
                                          "Ipopt interior point, exact first derivatives, L-BFGS Hessian, "
                                          "multi-start",
                                          [] { return from_module("ipopt"); });
#ifdef RECEPTUNE_HAVE_PAGMO
const detail::AutoRegister register_pagmo(optimizer_registry(), "pagmo",
                                          "pagmo2 baselines: sga, pso, pso_gen, de, sade, de1220, cmaes, xnes, "
                                          "gaco (option algorithm)",
                                          [] { return from_module("pagmo"); });
#endif

}  // namespace

}  // namespace receptune
