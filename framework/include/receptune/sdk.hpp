#pragma once
// The optimizer SDK: everything a search strategy needs beyond the gate (optimizer.hpp), the
// same helpers the built-in optimizers use, installed with the headers (docs/plugins.md):
//   sdk/random.hpp      portable random numbers (uniform, normal, index, chance) and derive_seed
//   sdk/options.hpp     hyperparameters as text: OptionTable, TabledOptimizer
//   sdk/box.hpp         uniform points, clipping, bounce-back repair
//   sdk/sampling.hpp    Halton points (seeded shift) and Latin hypercube samples
//   sdk/population.hpp  starting points, their batch evaluation, best index, stall counter
//   sdk/restart.hpp     start points and the restart loop of local solvers
#include <receptune/optimizer.hpp>
#include <receptune/sdk/box.hpp>
#include <receptune/sdk/options.hpp>
#include <receptune/sdk/population.hpp>
#include <receptune/sdk/random.hpp>
#include <receptune/sdk/restart.hpp>
#include <receptune/sdk/sampling.hpp>
