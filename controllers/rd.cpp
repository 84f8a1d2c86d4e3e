// RD: state-derivative feedback u = f^T x'' + g^T x' (method.md section 2); neutral closed loop.
#include "state_feedback.hpp"

#include <receptune/registry.hpp>

namespace receptune::controllers {
namespace {
class RdController final : public StateFeedback<1> {
 public:
  std::string name() const override { return "RD"; }
  std::string description() const override {
    return "state-derivative feedback u = f^T x'' + g^T x' (gains f1..fn, g1..gn; neutral)";
  }
};
}  // namespace
RECEPTUNE_REGISTER_CONTROLLER(RdController, "RD", "state-derivative feedback u = f^T x'' + g^T x' (gains f1..fn, g1..gn; neutral)");
}  // namespace receptune::controllers
