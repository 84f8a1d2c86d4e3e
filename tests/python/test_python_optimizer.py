"""Python optimizers (register_optimizer): their evaluations go through the run's counting gate,
they are refused past the budget, the result is the gate's best, and they work in design and bench
like the built-in ones."""
import json

import numpy as np
import pytest

import receptune


class RandomSearch:
    """Uniform random search in the box, seeded by the run's seed; remembers what it saw."""

    seen = []  # (view evaluations at the start, calls made, every (x, Evaluation))

    def __init__(self, batch=0, scale=1.0):
        self.batch = batch
        self.scale = scale

    def minimize(self, problem):
        rng = np.random.default_rng(problem.seed)
        start = problem.evaluations
        points = []
        calls = 0
        try:
            while True:
                if self.batch:
                    X = rng.uniform(problem.lower, problem.upper, size=(self.batch, problem.dimension))
                    calls += 1
                    b = problem.fitness_batch(X)
                    points += [(X[i], b.f[i], b.violation[i]) for i in range(len(b))]
                else:
                    x = rng.uniform(problem.lower, problem.upper)
                    calls += 1
                    e = problem.fitness(x)
                    points.append((x, e.f, e.violation))
        except receptune.BudgetExhausted as stop:
            RandomSearch.seen.append({"start": start, "calls": calls, "points": points, "stop": stop,
                                      "remaining": problem.remaining_budget, "budget": problem.budget})
            raise


def register(name="py-random", factory=RandomSearch, **kw):
    receptune.register_optimizer(name, factory, options={"batch": 0, "scale": 1.0}, replace=True, **kw)


@pytest.fixture(autouse=True)
def fresh():
    RandomSearch.seen.clear()
    register()
    yield
    for name in ("py-random", "py-bad", "py-other", "py-reader"):
        try:
            receptune.unregister_optimizer(name)
        except receptune.Error:
            pass


def best_of(points):
    """The gate's ranking rule (receptune/optimizer.hpp better()): feasible first, then lower
    violation, then lower f; the first of equals wins."""
    best = None
    for x, f, v in points:
        key = (v > 0, v, f)
        if best is None or key < best[0]:
            best = (key, x)
    return best[1]


@pytest.mark.parametrize("batch", [0, 7])
def test_every_call_is_counted_and_refused_past_the_budget(batch):
    d = receptune.design("mass_spring_1dof", "RE", "py-random", budget=150, seed=4,
                         optimizer_options={"batch": batch})
    (run,) = RandomSearch.seen
    # The design's detuned seeds went through the gate first, then every point of the optimizer:
    # together exactly the budget, and nothing past it.
    assert run["start"] == d["seeding_evaluations"] > 0
    assert d["evaluations"] == d["cost"]["evaluations"] == 150
    assert run["remaining"] == 0 and run["budget"] == 150
    assert run["stop"].status == "budget_exhausted" and run["stop"].evaluations == 150
    assert d["status"] == "budget_exhausted"
    if not batch:
        assert run["start"] + len(run["points"]) == 150 and run["calls"] == len(run["points"]) + 1
    else:
        # The last batch was cut short by the budget: its evaluated points (0 .. batch-1 of them,
        # not returned to the optimizer) count, the rest was refused.
        cut = 150 - run["start"] - len(run["points"])
        assert 0 <= cut < batch and run["calls"] == len(run["points"]) // batch + 1
    # The result is verified by the exact analysis.
    a = receptune.analyze("mass_spring_1dof", "RE", d["gains"])
    assert a["ms"] == d["ms"]


def test_the_result_is_the_gates_best_not_the_optimizers_claim():
    class Liar(RandomSearch):
        def minimize(self, problem):
            try:
                super().minimize(problem)
            except receptune.BudgetExhausted:
                pass
            return "found the optimum at the lower corner"  # it did not look there

    register("py-other", Liar)
    d = receptune.design("mass_spring_1dof", "RE", "py-other", budget=120, seed=2, seeding="none")
    (run,) = RandomSearch.seen
    assert d["seeding_evaluations"] == 0 and run["start"] == 0 and len(run["points"]) == 120
    assert d["status"] == "finished" and d["stop_reason"] == "found the optimum at the lower corner"
    np.testing.assert_array_equal(d["gains"], best_of(run["points"]))


def test_same_seed_same_design_and_options_reach_the_factory():
    made = []

    class Recording(RandomSearch):
        def __init__(self, batch, scale):
            made.append((batch, scale))
            super().__init__(batch, scale)

    register("py-other", Recording)
    a = receptune.design("mass_spring_1dof", "RE", "py-other", budget=80, seed=9, optimizer_options={"scale": 0.5})
    b = receptune.design("mass_spring_1dof", "RE", "py-other", budget=80, seed=9, optimizer_options={"scale": "0.5"})
    c = receptune.design("mass_spring_1dof", "RE", "py-other", budget=80, seed=10)
    np.testing.assert_array_equal(a["gains"], b["gains"])
    assert not np.array_equal(a["gains"], c["gains"])
    assert made == [(0, 0.5), (0, 0.5), (0, 1.0)]
    assert a["optimizer_options"] == {"batch": "0", "scale": "0.5"}


def test_listed_like_a_builtin():
    entry = {o["name"]: o for o in receptune.optimizers()}["py-random"]
    assert entry["origin"].startswith("python:") and entry["options"] == {"batch": "0", "scale": "1"}
    assert entry["uses_constraints"] is False


def test_registration_errors():
    with pytest.raises(receptune.Error, match=r"optimizer 'de' is already registered \(by built-in\)"):
        receptune.register_optimizer("de", RandomSearch)
    with pytest.raises(receptune.Error, match=r"replace=True\) replaces it"):
        receptune.register_optimizer("PY-RANDOM", RandomSearch)
    with pytest.raises(receptune.Error, match="must be letters, digits"):
        receptune.register_optimizer("my opt", RandomSearch)
    with pytest.raises(receptune.Error, match="factory must be callable"):
        receptune.register_optimizer("py-bad", 3)
    with pytest.raises(receptune.Error, match="the default must be a bool, int, float or str"):
        receptune.register_optimizer("py-bad", RandomSearch, options={"pop": [1]})
    with pytest.raises(receptune.Error, match="not registered from Python"):
        receptune.unregister_optimizer("de")


def test_bad_options_have_the_builtin_messages():
    with pytest.raises(receptune.Error) as e:
        receptune.design("mass_spring_1dof", "RE", "py-random", budget=50, optimizer_options={"pop": 3})
    assert str(e.value) == "py-random: unknown option 'pop' (= '3'); known options: batch, scale"
    with pytest.raises(receptune.Error) as e:
        receptune.design("mass_spring_1dof", "RE", "py-random", budget=50, optimizer_options={"batch": 1.5})
    assert str(e.value) == "py-random: option 'batch' = '1.5' is invalid: expected an integer"


def failing_design(factory, budget=60):
    receptune.register_optimizer("py-bad", factory, replace=True)
    return receptune.design("mass_spring_1dof", "RE", "py-bad", budget=budget, seed=1)


def test_a_python_exception_ends_the_run_as_optimizer_failed_with_its_message():
    class Boom:
        def minimize(self, problem):
            problem.fitness(problem.lower)
            raise TypeError("boom")

    d = failing_design(lambda: Boom())
    assert d["status"] == "optimizer_failed"
    assert "optimizer py-bad failed: raised TypeError: boom (at test_python_optimizer.py:" in d["stop_reason"]
    assert d["evaluations"] == d["seeding_evaluations"] + 1  # the gate's count, the failure included


def test_contract_breaks_end_the_run_even_when_caught():
    class WrongSize:
        def minimize(self, problem):
            try:
                problem.fitness(np.zeros(problem.dimension + 1))
            except receptune.Error as e:
                assert "asked for a point with 3 coordinates; the problem has 2" in str(e)
            try:
                problem.fitness_batch(np.zeros(problem.dimension))  # 1-D: not a batch
            except receptune.Error as e:
                assert "not a 2-D array" in str(e)
            for _ in range(5):
                problem.fitness(problem.upper)

    d = failing_design(lambda: WrongSize())
    assert d["status"] == "optimizer_failed"
    assert "asked for a point with 3 coordinates" in d["stop_reason"]


def test_a_nan_point_is_refused():
    class Nan:
        def minimize(self, problem):
            problem.fitness([float("nan")] * problem.dimension)

    d = failing_design(lambda: Nan())
    assert d["status"] == "optimizer_failed" and "is nan" in d["stop_reason"].lower()


def test_the_view_is_closed_after_the_run_and_bad_returns_are_failures():
    kept = []

    class Keep:
        def minimize(self, problem):
            kept.append(problem)
            problem.fitness(problem.lower)
            return {"status": "converged", "message": "tolerance reached"}

    d = failing_design(lambda: Keep())
    assert d["status"] == "converged" and d["stop_reason"] == "tolerance reached"
    with pytest.raises(receptune.Error, match="used after its run ended"):
        kept[0].fitness(kept[0].lower if False else [0.0, 0.0])

    class BadReturn:
        def minimize(self, problem):
            problem.fitness(problem.lower)
            return 42

    d = failing_design(lambda: BadReturn())
    assert d["status"] == "optimizer_failed" and "returned a int" in d["stop_reason"]


def test_clipped_into_the_box_and_evaluation_values():
    got = []

    class Outside:
        def minimize(self, problem):
            e = problem.fitness(problem.upper + 10.0)  # clipped to the upper corner
            u = problem.fitness(problem.upper)
            got.append((e.f, u.f, e.violation, u.violation, e.feasible, e.c_ineq.shape, problem.inequality_count))

    failing_design(lambda: Outside())
    (f1, f2, v1, v2, feas, shape, m) = got[0]
    assert f1 == f2 and v1 == v2 and shape == (m,)


SUITE = """
name = "py-optimizers"
seeds = [1, 2]
[budget]
evaluations = 120
[optimizers]
py-random-batch = {{ optimizer = "py-random", options = {{ batch = "{batch}" }} }}
[[cells]]
problem = "mass_spring_1dof"
controller = "RE"
formulation = "F1"
optimizers = ["py-random", "py-random-batch", "de"]
"""


def test_bench_runs_python_optimizers_beside_builtins(tmp_path):
    suite = tmp_path / "s.toml"
    suite.write_text(SUITE.format(batch=5))
    out = receptune.bench(suite, tmp_path / "o", jobs=2)
    assert out["records"] == 6
    records = receptune.bench_records(tmp_path / "o")
    if not isinstance(records, list):
        records = records.to_dict("records")
    by = {(r["optimizer_label"], r["seed"]): r for r in records}
    assert set(by) == {(o, s) for o in ("py-random", "py-random-batch", "de") for s in (1, 2)}
    for r in records:
        assert r["evaluations"] == 120 and r["status"] == "budget_exhausted"
    assert by[("py-random-batch", 1)]["config"]["optimizer_options"] == {"batch": "5", "scale": "1"}
    # Options enter the configuration hash: another batch size is another configuration.
    suite.write_text(SUITE.format(batch=6))
    with pytest.raises(receptune.Error, match="another configuration"):
        receptune.bench(suite, tmp_path / "o", jobs=1, resume=True)
    # The Python optimizer's records are like any other's (same seed, same result).
    again = tmp_path / "again.toml"
    again.write_text(SUITE.format(batch=5))
    receptune.bench(again, tmp_path / "o2", jobs=1)
    r2 = receptune.bench_records(tmp_path / "o2")
    if not isinstance(r2, list):
        r2 = r2.to_dict("records")
    for r in r2:
        assert r["gains"] == by[(r["optimizer_label"], r["seed"])]["gains"]
        assert r["config_hash"] == by[(r["optimizer_label"], r["seed"])]["config_hash"]


def test_budget_exhausted_is_not_swallowed_by_except_exception():
    assert issubclass(receptune.BudgetExhausted, BaseException)
    assert not issubclass(receptune.BudgetExhausted, Exception)

    class Careless:
        def minimize(self, problem):
            while True:  # would loop for ever if BudgetExhausted were an Exception
                try:
                    problem.fitness(problem.lower)
                except Exception:
                    pass

    d = failing_design(lambda: Careless())
    assert d["status"] == "budget_exhausted" and d["evaluations"] == 60


def test_python_optimizers_in_threads_give_the_sequential_results():
    """design() releases the GIL; each run's Python code takes it back: two designs with a Python
    optimizer on two threads finish and give what they give one after the other."""
    import threading

    alone = [receptune.design("mass_spring_1dof", "RE", "py-random", budget=100, seed=s)["gains"] for s in (1, 2)]
    got = {}

    def run(s):
        got[s] = receptune.design("mass_spring_1dof", "RE", "py-random", budget=100, seed=s)["gains"]

    threads = [threading.Thread(target=run, args=(s,)) for s in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not any(t.is_alive() for t in threads)
    np.testing.assert_array_equal(got[1], alone[0])
    np.testing.assert_array_equal(got[2], alone[1])


def test_the_problems_target_value_is_f1_f2s_tangency_tolerance_and_none_elsewhere():
    # F1/F2's goal for the stop rules is h <= tangency_tol / 100 (tangency_tol 1e-5 by default,
    # docs/optimizers.md "Default stopping rules"); F5 has none.
    seen = []

    class Reader:
        def minimize(self, problem):
            seen.append(problem.target_value)
            problem.fitness(problem.lower)

    receptune.register_optimizer("py-reader", lambda: Reader(), replace=True)
    for formulation in ("F1", "F2", "F5"):
        receptune.design("mass_spring_1dof", "RE", "py-reader", formulation=formulation, budget=60, seed=1)
    assert seen[:2] == [pytest.approx(1e-7, rel=1e-15)] * 2  # 1e-2 * 1e-5, one rounding
    assert seen[2] == float("-inf")
