// libFuzzer target: the FRF CSV reader and the measured plant built from what it accepts
// (interpolation tables, peak detection), evaluated once inside and once outside its band.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include <receptune/error.hpp>
#include <receptune/measured_plant.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const Eigen::MatrixXd d = receptune::MeasuredPlant::parse_csv(in, "fuzz.csv");
    const receptune::MeasuredPlant p(d, 0, {}, "fuzz.csv");
    const double lo = p.min_frequency(), hi = p.max_frequency();
    (void)p.output_receptance(receptune::cplx(0.0, 0.5 * (lo + hi)));
    (void)p.output_receptance(receptune::cplx(0.0, 2.0 * hi + 1.0));  // outside: must throw Error
  } catch (const receptune::Error&) {
  }
  return 0;
}
