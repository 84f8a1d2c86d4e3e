// RE: state feedback u = f^T x' + g^T x (method.md section 2).
#include "state_feedback.hpp"

#include <receptune/registry.hpp>

namespace receptune::controllers {
namespace {
class ReController final : public StateFeedback<0> {
 public:
  std::string name() const override { return "RE"; }
  std::string description() const override { return "state feedback u = f^T x' + g^T x (gains f1..fn, g1..gn)"; }
};
}  // namespace
RECEPTUNE_REGISTER_CONTROLLER(ReController, "RE", "state feedback u = f^T x' + g^T x (gains f1..fn, g1..gn)");
}  // namespace receptune::controllers
