// PIDA: PID plus acceleration feedback ka d^2e/dt^2 (method.md section 2); neutral closed loop.
#include "pid_law.hpp"

#include <receptune/registry.hpp>

namespace receptune::controllers {
namespace {
class PidaController final : public PidLaw<true> {
 public:
  std::string name() const override { return "PIDA"; }
  std::string description() const override {
    return "output feedback PID + acceleration on e = r - l x (gains kp, ki, kd, ka; neutral)";
  }
};
}  // namespace
RECEPTUNE_REGISTER_CONTROLLER(PidaController, "PIDA", "output feedback PID + acceleration on e = r - l x (gains kp, ki, kd, ka; neutral)");
}  // namespace receptune::controllers
