// PID: u = kp e + ki int e + kd de/dt on e = r - y, delayed by tau (method.md section 2).
#include "pid_law.hpp"

#include <receptune/registry.hpp>

namespace receptune::controllers {
namespace {
class PidController final : public PidLaw<false> {
 public:
  std::string name() const override { return "PID"; }
  std::string description() const override { return "output feedback PID on e = r - l x (gains kp, ki, kd)"; }
};
}  // namespace
RECEPTUNE_REGISTER_CONTROLLER(PidController, "PID", "output feedback PID on e = r - l x (gains kp, ki, kd)");
}  // namespace receptune::controllers
