#pragma once
// Optimizers written in Python (docs/python.md, "Python optimizers"): register_optimizer(name,
// factory) adds an entry to the optimizer registry, so `design` and `bench` find the name like a
// built-in's. The optimizer sees a ProblemView whose fitness(x) / fitness_batch(X) go through the
// run's Tracker (receptune/optimizer.hpp), the one counting gate of every optimizer: the same
// count, box clipping, distrust and best-so-far, and receptune.BudgetExhausted past the budget.
//
// GIL: the run (design, bench) goes on without it; the optimizer's Python code runs with it
// re-acquired, and each evaluation releases it again. Thread safety "none": a view serialises
// its evaluations (one at a time, whatever Python threads call it), as the gate requires.
#include <pybind11/pybind11.h>

namespace receptune::python {

/// register_optimizer, unregister_optimizer, ProblemView, Evaluation, BatchEvaluation and
/// BudgetExhausted in module `m`.
void bind_python_optimizers(pybind11::module_& m);

}  // namespace receptune::python
