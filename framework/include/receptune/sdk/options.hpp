#pragma once
// Hyperparameters as text, for optimizers (part of the installed optimizer SDK, receptune/sdk.hpp).
// Each optimizer lists its fields once - key, reference to the field, accepted range - and gets
// set_option() and options() from the table, with one-line errors that name the optimizer, the
// key and the value (Ceres-style: every check before the first evaluation; cross-field checks go
// in Optimizer::validate()).
//
//   struct MyOptions {
//     long population = 50;
//     double rate = 0.1;
//     void describe(sdk::OptionTable& t) {
//       t.integer("population", population, [](long v) { return v >= 2 && v <= sdk::kMaxPopulation; },
//                 "an integer in [2, 1000000]");
//       t.real("rate", rate, [](double v) { return v > 0 && v <= 1; }, "a number in (0, 1]");
//     }
//   };
//   class MyOptimizer : public sdk::TabledOptimizer<MyOptions> { ... options_ holds the values ... };
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <receptune/optimizer.hpp>

namespace receptune::sdk {

/// Upper bound of every size option (populations, swarms, windows): a bigger one is refused
/// with a one-line error instead of an allocation failure.
constexpr long kMaxPopulation = 1000000;

/// Shortest faithful text of a number ("%.15g"), for option listings and messages.
std::string format_number(double v);

class OptionTable {
 public:
  explicit OptionTable(std::string optimizer) : optimizer_(std::move(optimizer)) {}
  /// `rule` describes the accepted range in the error message, e.g. "an integer >= 2".
  void integer(const std::string& key, long& value, std::function<bool(long)> ok, const std::string& rule);
  void real(const std::string& key, double& value, std::function<bool(double)> ok, const std::string& rule);
  void choice(const std::string& key, std::string& value, std::vector<std::string> choices);
  /// Parses and checks `text` for `key`; throws Error (unknown key: the known ones are listed).
  void set(const std::string& key, const std::string& text) const;
  std::map<std::string, std::string> values() const;

 private:
  template <class T>
  void number(const std::string& key, T& value, std::function<bool(T)> ok, const std::string& rule);
  struct Entry {
    std::string key;
    std::function<void(const std::string&)> set;
    std::function<std::string()> get;
  };
  [[noreturn]] void bad_value(const std::string& key, const std::string& text, const std::string& rule) const;
  std::string optimizer_;
  std::vector<Entry> entries_;
};

/// An optimizer whose hyperparameters live in an `Options` struct with a member
/// `void describe(OptionTable&)` listing every field: set_option() and options() come from it.
template <class Options>
class TabledOptimizer : public Optimizer {
 public:
  void set_option(const std::string& key, const std::string& value) override {
    OptionTable table(name());
    options_.describe(table);
    table.set(key, value);
  }
  std::map<std::string, std::string> options() const override {
    Options copy = options_;  // describe() binds references; the listing only reads them
    OptionTable table(name());
    copy.describe(table);
    return table.values();
  }
  const Options& settings() const { return options_; }

 protected:
  Options options_;
};

}  // namespace receptune::sdk
