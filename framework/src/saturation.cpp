// Actuator saturation options (saturation.hpp).
#include <receptune/saturation.hpp>

#include <cmath>
#include <cstdlib>

#include <receptune/error.hpp>

namespace receptune {

namespace {
double number(const std::string& t, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v))
    throw Error(what + ": '" + t + "' is not a finite number");
  return v;
}
}  // namespace

void Saturation::validate() const {
  if (std::isnan(lo) || std::isnan(hi) || !(lo < hi)) throw Error("saturation: the limits need lo < hi");
  if (!(tracking_time >= 0) || !std::isfinite(tracking_time))
    throw Error("saturation: the back-calculation time Tt must be > 0");
}

void parse_saturation_limits(const std::string& text, Saturation& s) {
  const auto comma = text.find(',');
  if (comma == std::string::npos) {
    const double u = number(text, "--saturation");
    if (!(u > 0)) throw Error("--saturation U needs U > 0 (symmetric limits -U, U); or give lo,hi");
    s.lo = -u;
    s.hi = u;
  } else {
    s.lo = number(text.substr(0, comma), "--saturation lo");
    s.hi = number(text.substr(comma + 1), "--saturation hi");
    if (!(s.lo < s.hi)) throw Error("--saturation lo,hi needs lo < hi");
  }
}

void parse_anti_windup(const std::string& text, Saturation& s) {
  if (text == "none") {
    s.anti_windup = AntiWindup::None;
  } else if (text == "clamping") {
    s.anti_windup = AntiWindup::Clamping;
  } else if (text.rfind("back-calculation", 0) == 0) {
    s.anti_windup = AntiWindup::BackCalculation;
    const std::string rest = text.substr(16);
    if (!rest.empty()) {
      if (rest[0] != ':') throw Error("--anti-windup back-calculation[:Tt] (got '" + text + "')");
      const double tt = number(rest.substr(1), "--anti-windup back-calculation:Tt");
      if (!(tt > 0)) throw Error("--anti-windup back-calculation:Tt needs Tt > 0");
      s.tracking_time = tt;
    }
  } else {
    throw Error("--anti-windup must be none, clamping or back-calculation[:Tt] (got '" + text + "')");
  }
}

Saturation saturation_from_text(const std::optional<std::string>& limits, const std::optional<std::string>& anti_windup) {
  Saturation s;
  if (!limits) {
    if (anti_windup) throw Error("--anti-windup needs --saturation U (or lo,hi): without limits nothing winds up");
    return s;
  }
  parse_saturation_limits(*limits, s);
  if (anti_windup) parse_anti_windup(*anti_windup, s);
  return s;
}

std::string to_string(AntiWindup a) {
  switch (a) {
    case AntiWindup::None: return "none";
    case AntiWindup::Clamping: return "clamping";
    case AntiWindup::BackCalculation: return "back-calculation";
  }
  return "none";
}

}  // namespace receptune
