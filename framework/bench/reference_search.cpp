#include <receptune/bench/reference_search.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <receptune/bench/provenance.hpp>
#include <receptune/bench/references.hpp>
#include <receptune/bench/suite.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/design.hpp>
#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune::bench {

namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Candidate {
  std::string source;
  Eigen::VectorXd gains;
  double value = kNaN;
  std::string why;  ///< "" when it meets the cell's constraints
  long evaluations = 0;
};

/// A design cell: the suite's cells that differ only by their optimizer.
struct DesignCell {
  std::vector<const BenchCell*> variants;  ///< one per optimizer label searched
  std::vector<Candidate> candidates;
  std::string note;
  std::string agreement;  ///< how the polished starts agree (agreement_text)
  bool finished = false;  ///< all its runs are in and finish_cell ran
  std::optional<ReferenceValue> entry;
  std::string problem_file;
  const BenchCell& cell() const { return *variants.front(); }
  std::string name() const { return cell().problem_name + "/" + cell().controller + "/" + cell().formulation; }
};

std::string design_key(const BenchCell& c) {
  std::string k = c.problem + "\n" + c.controller + "\n" + c.formulation;
  for (const auto& [key, v] : c.options.values)
    if (key != "optimizer") k += "\n" + key + "=" + v;
  return k;
}

std::vector<DesignCell> design_cells(const Suite& suite, const ReferenceOptions& o) {
  std::map<std::string, size_t> index;
  std::vector<DesignCell> out;
  for (const BenchCell& c : suite.cells) {
    if (!o.optimizers.empty() &&
        std::find(o.optimizers.begin(), o.optimizers.end(), c.optimizer.label) == o.optimizers.end())
      continue;
    const std::string k = design_key(c);
    auto it = index.find(k);
    if (it == index.end()) {
      it = index.emplace(k, out.size()).first;
      out.emplace_back();
    }
    out[it->second].variants.push_back(&c);
  }
  if (out.empty()) throw Error("no cell of the suite has one of the optimizers asked for");
  return out;
}

struct Context {
  Problem problem;
  std::shared_ptr<Loop> loop;
};
Context context_of(const BenchCell& c) {
  Context x{load_problem(c.problem), nullptr};
  std::shared_ptr<const Controller> ctrl(controller_registry().create(c.controller));
  x.loop = std::make_shared<Loop>(x.problem.plant, ctrl, x.problem.delay);
  return x;
}

Candidate verified(const Context& x, const DesignSpec& spec, const Eigen::VectorXd& gains, std::string source) {
  Candidate c;
  c.source = std::move(source);
  c.gains = gains;
  c.value = verified_value(x.problem, *x.loop, spec, gains, c.why);
  return c;
}

/// One long run of one optimizer variant and seed.
Candidate search_run(const Suite& suite, const BenchCell& variant, std::uint64_t seed, long budget) {
  const Context x = context_of(variant);
  DesignText text = run_design_text(x.problem, suite, variant, seed);
  text.values["budget"] = std::to_string(budget);
  text.values["time_limit"] = "0";
  const DesignSpec spec = make_design_spec(x.problem, *x.loop, text);
  const DesignOutcome out = run_design(x.problem, x.loop, spec);
  Candidate c;
  c.source = variant.optimizer.label + " seed " + std::to_string(seed);
  c.evaluations = out.evaluations;
  if (out.gains.size() != static_cast<Eigen::Index>(x.loop->parameter_names().size())) {
    c.why = out.failure;
    return c;
  }
  Candidate v = verified(x, spec, out.gains, c.source);
  v.evaluations = out.evaluations;
  return v;
}

/// The cell's spec (seed 0; the search options do not change the value's definition).
DesignSpec cell_spec(const Suite& suite, const Context& x, const BenchCell& c) {
  return make_design_spec(x.problem, *x.loop, run_design_text(x.problem, suite, c, 0));
}

const Candidate* best_of(const std::vector<Candidate>& cs) {
  const Candidate* best = nullptr;
  for (const Candidate& c : cs)
    if (c.why.empty() && std::isfinite(c.value) && (!best || c.value < best->value)) best = &c;
  return best;
}

/// The feasible candidates, best first.
std::vector<const Candidate*> ranked(const std::vector<Candidate>& cs) {
  std::vector<const Candidate*> out;
  for (const Candidate& c : cs)
    if (c.why.empty() && std::isfinite(c.value)) out.push_back(&c);
  std::stable_sort(out.begin(), out.end(), [](const Candidate* a, const Candidate* b) { return a->value < b->value; });
  return out;
}

/// A chain of local NLopt polishes from `start`: each round starts again from the previous
/// round's best (a fresh initial step), without the optimizer's own restarts from random points,
/// until a round improves by less than 1e-12 relative or `rounds` rounds are done.
Candidate polish_chain(const Suite& suite, const ReferenceOptions& o, const Context& x, const DesignCell& d,
                       const DesignSpec& spec, const Candidate& start) {
  Candidate best = start;
  best.source = "nlopt " + o.polish_algorithm + " polish of " + start.source;
  best.evaluations = 0;
  for (long round = 0; round < o.polish_rounds; ++round) {
    DesignText text = run_design_text(x.problem, suite, d.cell(), 1);
    text.values["optimizer"] = "nlopt";
    text.optimizer_options = {{"algorithm", o.polish_algorithm}, {"restarts", "0"}};
    text.values["seeding"] = "none";
    text.values["restarts"] = "none";
    text.values["budget"] = std::to_string(o.polish_budget);
    text.values["time_limit"] = "0";
    DesignSpec polish = make_design_spec(x.problem, *x.loop, text);
    polish.initial = best.gains;
    const DesignOutcome out = run_design(x.problem, x.loop, polish);
    best.evaluations += out.evaluations;
    if (out.gains.size() != best.gains.size()) break;
    Candidate c = verified(x, spec, out.gains, best.source);
    if (!c.why.empty() || !(c.value < best.value)) break;
    const bool small = best.value - c.value <= 1e-12 * std::fabs(best.value);
    c.evaluations = best.evaluations;
    best = c;
    if (small) break;
  }
  return best;
}

/// The agreement of the polished starts with the best value: the largest difference (relative,
/// or absolute for h-type values as the bench's check) and how many lie within 1e-6 of it.
std::string agreement_text(const std::vector<Candidate>& polished, double best, bool h) {
  double worst = 0.0;
  size_t within = 0;
  for (const Candidate& c : polished) {
    if (!c.why.empty() || !std::isfinite(c.value)) continue;
    const double diff = h ? c.value - best : (c.value - best) / std::fabs(best);
    worst = std::max(worst, diff);
    within += diff <= 1e-6 ? 1 : 0;
  }
  std::ostringstream t;
  t << within << " of " << polished.size() << " independent polished starts agree with the value to 1e-6 "
    << (h ? "absolute" : "relative") << " (largest difference " << table_number(worst, 3) << ")";
  return t.str();
}

/// Published designs, polishes from the best runs, and the entry (checked as the bench checks it).
void finish_cell(const Suite& suite, const ReferenceOptions& o, DesignCell& d) {
  // The runs finish in any order: sorted, the result does not depend on it.
  std::sort(d.candidates.begin(), d.candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.source < b.source; });
  const Context x = context_of(d.cell());
  d.problem_file = x.problem.source_path;
  const DesignSpec spec = cell_spec(suite, x, d.cell());
  for (const PublishedDesign& p : x.problem.published)
    if (upper(p.controller) == upper(d.cell().controller)) {
      const Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(p.gains.data(), static_cast<Eigen::Index>(p.gains.size()));
      d.candidates.push_back(verified(x, spec, g, "published " + p.label));
    }
  std::vector<Candidate> polished;
  if (o.polish_budget > 0 && o.polish_rounds > 0) {
    const std::vector<const Candidate*> starts = ranked(d.candidates);
    for (size_t k = 0; k < starts.size() && k < static_cast<size_t>(o.polish_starts); ++k) {
      try {
        polished.push_back(polish_chain(suite, o, x, d, spec, *starts[k]));
      } catch (const std::exception& e) {  // e.g. a published best outside the search box
        d.note += (d.note.empty() ? "" : "; ") + ("polish of " + starts[k]->source + " not run: " + one_line(e.what()));
      }
    }
    d.candidates.insert(d.candidates.end(), polished.begin(), polished.end());
  }
  const Candidate* best = best_of(d.candidates);
  if (!best) {
    d.note += (d.note.empty() ? "" : "; ") + std::string("no candidate meets the cell's constraints");
    return;
  }
  if (!polished.empty()) d.agreement = agreement_text(polished, best->value, h_type(spec.formulation));
  const FormulationOptions& f = spec.formulation;
  ReferenceValue r;
  r.index = 1;
  r.controller = upper(d.cell().controller);
  r.formulation = to_string(f.kind);
  if (f.kind != FormulationKind::F1 && f.kind != FormulationKind::F2) r.objective = to_string(f.objective);
  if (!h_type(f)) {
    r.scenario = to_string(f.simulation.scenario);
    // A [[reference]] entry names derivative_on only: the weights (1, 0) and (1, 1).
    const SetpointWeights& w = f.simulation.setpoint;
    if (w.b != 1.0 || (w.c != 0.0 && w.c != 1.0))
      throw Error("a reference value is written with derivative_on only; setpoint weights " + exact_number_text(w.b) +
                  "," + exact_number_text(w.c) + " have no [[reference]] form");
    r.derivative_on = w.c == 1.0 ? "error" : "measurement";
    r.horizon = f.simulation.horizon;
  }
  if (f.tangency_tol != FormulationOptions{}.tangency_tol) r.tangency_tol = f.tangency_tol;
  if (f.kind == FormulationKind::F4) r.alpha = f.alpha;
  r.ms = f.ms;
  r.value = best->value;
  r.gains.assign(best->gains.data(), best->gains.data() + best->gains.size());
  std::string searched;
  for (const BenchCell* v : d.variants) searched += (searched.empty() ? "" : ", ") + v->optimizer.label;
  std::string seeds;
  for (std::uint64_t s : o.seeds) seeds += (seeds.empty() ? "" : ", ") + std::to_string(s);
  r.provenance = "receptune reference " + fs::path(suite.path).filename().string() + " at " + git_commit() +
                 ": best verified value of " + searched + " x seeds " + seeds + " x " + std::to_string(o.budget) +
                 " evaluations (seeding included), the published designs" +
                 (polished.empty() ? std::string()
                                   : ", and chains of NLopt " + o.polish_algorithm + " polishes (up to " +
                                         std::to_string(o.polish_rounds) + " x " + std::to_string(o.polish_budget) +
                                         " evaluations) from the " + std::to_string(polished.size()) +
                                         " best of them") +
                 "; the best: " + best->source + (d.agreement.empty() ? std::string() : "; " + d.agreement);
  Problem with = x.problem;
  with.references = {r};
  const ReferenceValue* found = find_reference(with, *x.loop, spec);
  if (!found) throw Error(d.name() + ": the entry would not match its own cell");
  check_reference(with, *x.loop, spec, *found);
  d.entry = r;
}

void write_outputs(const std::vector<DesignCell>& cells, const ReferenceOptions& o, ReferenceOutcome& outcome) {
  fs::create_directories(o.out_dir);
  std::map<std::string, std::string> by_file;
  std::ostringstream md;
  md << "# Reference values\n\nPer design cell: the entry's value and every candidate (verified value; `-` when it "
        "misses the cell's constraints). Paste references.toml's entries into the problem files.\n\n";
  for (const DesignCell& d : cells) {
    md << "## " << d.name() << "\n\n";
    if (d.entry) md << "Entry: " << exact_number_text(d.entry->value) << ". " << d.entry->provenance << "\n\n";
    if (!d.note.empty()) md << d.note << "\n\n";
    if (!d.agreement.empty()) md << "Convergence: " << d.agreement << ".\n\n";
    md << "| candidate | value | evaluations |\n|---|---|---|\n";
    for (const Candidate& c : d.candidates)
      md << "| " << c.source << " | " << (c.why.empty() ? exact_number_text(c.value) : "- (" + c.why + ")") << " | "
         << c.evaluations << " |\n";
    md << "\n";
    if (d.entry) by_file[d.problem_file] += "\n" + reference_toml(*d.entry);
  }
  std::ostringstream toml;
  for (const auto& [file, text] : by_file) toml << "# ---- " << fs::path(file).filename().string() << "\n" << text << "\n";
  const fs::path t = fs::path(o.out_dir) / "references.toml", m = fs::path(o.out_dir) / "references.md";
  for (const auto& [p, s] : {std::pair{t, toml.str()}, std::pair{m, md.str()}}) {
    std::ofstream f(p, std::ios::binary);
    if (!f || !(f << s)) throw Error("cannot write '" + p.string() + "'");
    outcome.files.push_back(p.string());
  }
}

/// Runs task(i) for i in [0, n) on `jobs` threads; the first exception is rethrown.
template <class F>
void parallel_for(size_t n, long jobs, F task) {
  std::atomic<size_t> next{0};
  std::exception_ptr failure;
  std::mutex m;
  auto worker = [&] {
    for (size_t i = next++; i < n; i = next++) {
      try {
        task(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!failure) failure = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> threads;
  for (long t = 0; t < std::max(1L, std::min<long>(jobs, static_cast<long>(n))); ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace

ReferenceOutcome compute_references(const std::string& suite_path, const ReferenceOptions& o, BenchObserver& observer) {
  if (o.out_dir.empty()) throw Error("reference needs --out DIR");
  if (o.budget < 1 || o.seeds.empty()) throw Error("reference needs a budget >= 1 and at least one seed");
  if (o.jobs < 1 || o.jobs > 1024) throw Error("jobs must be between 1 and 1024");
  const Suite suite = load_suite(suite_path);
  validate_suite(suite);
  std::vector<DesignCell> cells = design_cells(suite, o);
  if (o.only_missing) {  // the cells whose problem file has no entry for them yet
    std::vector<DesignCell> missing;
    for (DesignCell& d : cells) {
      const Context x = context_of(d.cell());
      if (!find_reference(x.problem, *x.loop, cell_spec(suite, x, d.cell()))) missing.push_back(std::move(d));
    }
    observer.note("reference: " + std::to_string(cells.size() - missing.size()) + " of " +
                  std::to_string(cells.size()) + " design cells already have an entry (skipped)");
    if (missing.empty()) throw Error("every design cell of the suite already has a [[reference]] entry");
    cells = std::move(missing);
  }
  struct Task {
    size_t cell;
    const BenchCell* variant;
    std::uint64_t seed;
  };
  std::vector<Task> tasks;
  for (size_t i = 0; i < cells.size(); ++i)
    for (const BenchCell* v : cells[i].variants)
      for (std::uint64_t s : o.seeds) tasks.push_back({i, v, s});
  observer.note("reference: " + std::to_string(cells.size()) + " design cells, " + std::to_string(tasks.size()) +
                " runs of " + std::to_string(o.budget) + " evaluations, " + std::to_string(o.jobs) + " thread(s)");
  std::mutex m;
  std::vector<size_t> left(cells.size(), 0);
  for (const Task& t : tasks) ++left[t.cell];
  parallel_for(tasks.size(), o.jobs, [&](size_t i) {
    Candidate c = search_run(suite, *tasks[i].variant, tasks[i].seed, o.budget);
    DesignCell* done = nullptr;
    {
      std::lock_guard<std::mutex> lock(m);
      cells[tasks[i].cell].candidates.push_back(std::move(c));
      if (--left[tasks[i].cell] == 0) done = &cells[tasks[i].cell];
    }
    if (!done) return;
    finish_cell(suite, o, *done);  // the cell's runs are all in: published designs, polish, entry
    std::lock_guard<std::mutex> lock(m);
    done->finished = true;
    // The files so far (the finished cells), so that an interrupted computation keeps them.
    std::vector<DesignCell> finished;
    for (const DesignCell& d : cells)
      if (d.finished) finished.push_back(d);
    ReferenceOutcome partial;
    write_outputs(finished, o, partial);
    observer.note("reference: " + done->name() + ": " +
                  (done->entry ? exact_number_text(done->entry->value) + " (" + best_of(done->candidates)->source + ")"
                               : "none (" + done->note + ")"));
  });
  ReferenceOutcome outcome;
  outcome.cells = cells.size();
  outcome.runs = tasks.size();
  for (const DesignCell& d : cells) outcome.found += d.entry ? 1 : 0;
  write_outputs(cells, o, outcome);
  return outcome;
}

}  // namespace receptune::bench
