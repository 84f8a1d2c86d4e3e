#pragma once
// The design options as text and the design record, for `design` and `bench`: they live in the
// bench library (receptune/bench/design_text.hpp) so that the Python module uses the same ones.
#include <receptune/bench/design_text.hpp>

namespace receptune::cli {

using bench::design_json;
using bench::design_text_from_problem;
using bench::DesignText;
using bench::make_design_spec;
using bench::merge;

}  // namespace receptune::cli
