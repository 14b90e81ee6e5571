#pragma once
// Problem, budget, result and the Optimizer interface. This folder knows nothing of pendulums:
// a Problem is a box and a batch objective.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace opt {

// Evaluates rows of a row-major matrix: x.size() == f.size() * dimension. Must be deterministic
// for the seeded-reproducibility contract; may run in parallel internally.
using BatchObjective = std::function<void(std::span<const double> x, std::span<double> f)>;

// A batch objective that may stop evaluating row i once it has proven that row's value ≥
// thresholds[i] (a +inf threshold: never), writing kAbandoned in place of it (early stop,
// docs/optimisation.md §9). Otherwise as BatchObjective, with the same values.
using BoundedObjective = std::function<void(
    std::span<const double> x, std::span<const double> thresholds, std::span<double> f)>;

// What a BoundedObjective writes for an abandoned row: its value is ≥ its threshold, nothing more.
inline constexpr double kAbandoned = std::numeric_limits<double>::infinity();

// Thrown by an objective that abandons a batch because the run was cancelled (a batch can take
// seconds: the cost engine stops between rollouts). The session counts none of the batch and
// stops as interrupted, keeping the best point of the batches before it.
struct EvaluationCancelled : std::exception {
    const char* what() const noexcept override { return "evaluation cancelled"; }
};

struct Problem {
    std::vector<double> lower, upper;  // finite, lower < upper
    std::vector<std::string> names;    // one per variable, used for history columns
    BatchObjective objective;
    // Optional: the objective with thresholds, for algorithms that only need to know whether a
    // value is below one (Session::evaluate with thresholds). Empty: objective is used.
    BoundedObjective bounded_objective;
    // Any non-finite objective value is replaced by this before an algorithm sees it, so NaN
    // never reaches NLopt and never becomes a best point.
    double non_finite_value = 1e30;
    // The objective's value is a function of the point's bits alone (a simulation: no noise, no
    // state). A session then evaluates each distinct point once and reuses its exact value when
    // the point comes again, in the same batch or a later one (docs/optimisation.md §9a): a PSO
    // swarm clamped onto a corner of the box asks for that one point thousands of times. Every
    // request still counts as an evaluation; values, best point and history are those of
    // evaluating every point.
    bool memoize = false;

    std::size_t dimension() const { return lower.size(); }
    // Throws std::invalid_argument describing the first inconsistency.
    void validate() const;
};

// The paper's PSO budget, 30 particles × 100 iterations: the default budget of every method
// that has no own (NLopt), of a comparison suite and of `tuner reproduce`.
inline constexpr std::uint64_t kPaperBudget = 3000;

// Stopping rules shared by every algorithm (docs/optimisation.md §2).
struct Budget {
    std::optional<std::uint64_t> max_evals;  // hard cap; default: the algorithm's own
    std::optional<double> time_limit_s;      // no new evaluation starts after this
    std::optional<double> target;            // stop at the first evaluation at or below it
};

enum class StopReason { max_evals, time_limit, target, converged, interrupted };
std::string_view stop_reason_name(StopReason r);

// One row per iteration (per evaluation for one-point methods), docs/optimisation.md §7.
struct HistoryRow {
    std::uint64_t iteration = 0;
    std::uint64_t evaluations = 0;
    double wall_time_s = 0;
    double best_cost = 0;
    std::vector<double> best_x;
};

using Observer = std::function<void(const HistoryRow&)>;

struct RunOptions {
    std::uint64_t seed = 1;
    Budget budget;
    Observer observer;                          // after every history row; keep it cheap
    const std::atomic<bool>* cancel = nullptr;  // set to stop at the next iteration
    std::optional<std::vector<double>> x0;      // a starting point, if the method can use one
    // Seconds on a monotonic clock, read for the time limit and the history's wall times.
    // Unset: std::chrono::steady_clock. Tests set it to a simulated clock so that time-limit
    // rules are checked exactly, whatever the machine's load.
    std::function<double()> clock;
    // Early stop (docs/optimisation.md §9): let algorithms pass thresholds to the problem's
    // bounded objective. Off: every evaluation runs to its end (each cost is known, e.g. for an
    // export of every evaluation); the result, history and stop reason are the same bits.
    bool early_stop = true;
    // Keep every evaluation's own cost in Result::evaluation_costs (IOHprofiler's "current f(x)"
    // at every evaluation, tuner --ioh-all). Costs are recorded as the session sees them, so an
    // objective that may return inexact costs (an early-abandoned rollout) must give exact ones
    // when this is set.
    bool record_evaluations = false;
};

// An evaluation whose cost was strictly below every earlier one (the first evaluation is one).
struct Improvement {
    std::uint64_t evaluation = 0;  // 1-based index of the evaluation in the run
    double cost = 0;
};

struct Result {
    std::string algorithm;
    std::vector<double> best_x;
    double best_cost = 0;
    std::uint64_t evaluations = 0;
    std::uint64_t abandoned = 0;  // of the evaluations, those early stop abandoned
    std::uint64_t reused = 0;     // of the evaluations, those answered by an earlier one
    double wall_time_s = 0;
    StopReason stop_reason = StopReason::converged;
    std::vector<HistoryRow> history;
    std::vector<std::string> names;
    // Every strict improvement of the best cost, in order, at the evaluation that made it.
    std::vector<Improvement> improvements;
    double last_cost = 0;  // the cost of the last evaluation (valid when evaluations > 0)
    // Every evaluation's cost, in order, when RunOptions::record_evaluations was set; else empty.
    std::vector<double> evaluation_costs;

    // One line: algorithm, best cost, evaluations, wall time, stop reason.
    std::string brief_report() const;
    // Several lines: the brief report, best point by name, convergence milestones.
    std::string full_report() const;
};

class Session;

class Optimizer {
  public:
    virtual ~Optimizer() = default;
    virtual std::string name() const = 0;
    // Budget used when RunOptions::budget.max_evals is unset.
    virtual std::uint64_t default_max_evals(std::size_t dimension) const = 0;

    // Validates the problem and options once, runs, and returns the best point found.
    // An exception thrown by the objective reaches the caller with its own type.
    Result minimize(const Problem& problem, const RunOptions& options) const;

    // Runs inside an existing session (the building block of multi-stage methods).
    virtual void run(Session& session) const = 0;
};

// The evaluation context an algorithm runs in: applies the budget, keeps the best point and
// the history, and tells the algorithm when to stop. Algorithms only propose points.
class Session {
  public:
    Session(const Problem& problem, const RunOptions& options, std::uint64_t max_evals);

    const Problem& problem() const { return problem_; }
    std::size_t dimension() const { return problem_.dimension(); }
    std::uint64_t seed() const { return options_.seed; }
    // Where a method that takes a starting point starts (RunOptions::x0, or a previous stage's
    // best).
    const std::optional<std::vector<double>>& x0() const { return x0_; }
    void set_start_point(std::vector<double> x) { x0_ = std::move(x); }

    // Evaluates the first rows of x (row-major), as many as the budget allows, writes their
    // values to f and returns how many were evaluated; 0 means stop. Appends one history row.
    // Every point is clamped onto the box before it is evaluated (no evaluation leaves it).
    std::size_t evaluate(std::span<const double> x, std::span<double> f);
    // The same with a threshold per row, for an algorithm that only asks whether f[i] <
    // thresholds[i]: f[i] may then be kAbandoned (+inf) for a row whose value is ≥ its threshold
    // (early stop, when the problem has a bounded objective and RunOptions::early_stop is set;
    // else every value is exact). An abandoned row counts as an evaluation and never becomes the
    // best point; for threshold ≥ the best cost so far, the best point, best cost and history are
    // those of the exact evaluation.
    std::size_t evaluate(std::span<const double> x, std::span<double> f,
                         std::span<const double> thresholds);
    double evaluate_one(std::span<const double> x);  // NaN if not evaluated (stopped)

    // True once a stopping rule fired (or the stage cap was reached).
    bool should_stop();
    std::uint64_t evaluations() const { return evaluations_; }
    std::uint64_t abandoned() const { return abandoned_; }
    // Evaluations the algorithm may still spend (respecting the stage cap, if set).
    std::uint64_t remaining() const;
    // Restricts the current stage to `cap` total evaluations (nullopt: lift it).
    void set_stage_cap(std::optional<std::uint64_t> cap) { stage_cap_ = cap; }

    bool has_best() const { return !best_x_.empty(); }
    const std::vector<double>& best_x() const { return best_x_; }
    double best_cost() const { return best_cost_; }
    double elapsed_s() const;

    Result finish(std::string algorithm);

  private:
    const Problem& problem_;
    const RunOptions& options_;
    std::uint64_t max_evals_;
    std::optional<std::uint64_t> stage_cap_;
    std::optional<std::vector<double>> x0_;
    double now_s() const;
    double start_s_;
    std::uint64_t evaluations_ = 0;
    std::uint64_t abandoned_ = 0;
    std::optional<StopReason> stop_;
    std::vector<double> best_x_;
    double best_cost_ = 0;
    std::vector<HistoryRow> history_;
    std::vector<Improvement> improvements_;
    double last_cost_ = 0;
    std::vector<double> evaluation_costs_;
    std::vector<double> clamped_;  // the batch being evaluated, clamped onto the box
    // Problem::memoize: every exact value met so far, by the point's bits (at most kMemoLimit
    // points; later ones are evaluated every time), and the number of requests it answered.
    struct BitsHash {
        std::size_t operator()(const std::vector<std::uint64_t>& v) const noexcept;
    };
    static constexpr std::size_t kMemoLimit = 1 << 16;
    std::unordered_map<std::vector<std::uint64_t>, double, BitsHash> memo_;
    std::uint64_t reused_ = 0;
    void evaluate_memoized(std::span<const double> x, std::span<const double> thresholds,
                           std::span<double> f, bool bounded);

  public:
    // Evaluations answered from earlier ones (Problem::memoize), counted in evaluations() too.
    std::uint64_t reused() const { return reused_; }
};

// Thrown for an unknown algorithm name or a bad setting; apps map it to exit code 2.
class AlgorithmError : public std::invalid_argument {
  public:
    using std::invalid_argument::invalid_argument;
};

// Knobs the command line may override; each algorithm takes what applies to it.
struct AlgorithmSettings {
    std::optional<std::size_t> swarm;
    std::optional<std::size_t> iterations;
};

// "pso" (= "pso:paper"), "pso:clerc", "pso:linear", "nlopt:NAME" (any derivative-free NLopt
// algorithm, e.g. nlopt:GN_DIRECT_L, nlopt:GN_MLSL_LDS+LN_SBPLX), and two stages "A>B".
std::unique_ptr<Optimizer> make_optimizer(const std::string& name, const AlgorithmSettings& = {});

struct AlgorithmInfo {
    std::string name;
    std::string summary;
};
std::vector<AlgorithmInfo> list_algorithms();

}  // namespace opt
