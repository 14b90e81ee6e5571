#include "apps/mpi/mpi_support.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "apps/common/app_common.hpp"
#include "apps/suite/suite.hpp"

#ifdef TUNER_WITH_MPI
#include <mpi.h>
#endif

namespace pendulum::app::mpi {

std::pair<std::size_t, std::size_t> share_of(std::size_t jobs, int rank, int size) {
    const auto s = static_cast<std::size_t>(size), r = static_cast<std::size_t>(rank);
    return {jobs * r / s, jobs * (r + 1) / s};
}

bool fault_injected(const World& world, const char* phase) {
    const char* spec = std::getenv("TUNER_MPI_FAULT");
    if (!spec) return false;
    const std::string_view s(spec), p(phase);
    if (s.size() <= p.size() + 1 || s.substr(0, p.size()) != p || s[p.size()] != ':') return false;
    return std::atoi(spec + p.size() + 1) == world.rank;
}

// ---------------------------------------------------------------------------------------------
// Run records as bytes: integers and doubles as their 8-byte patterns, strings and vectors with a
// length first. Both ends are the same binary, so no byte-order or padding question arises.

namespace {

class Writer {
  public:
    void u64(std::uint64_t x) { raw(&x, sizeof x); }
    void f64(double x) { raw(&x, sizeof x); }
    void str(const std::string& s) {
        u64(s.size());
        raw(s.data(), s.size());
    }
    void vec(const std::vector<double>& v) {
        u64(v.size());
        raw(v.data(), v.size() * sizeof(double));
    }
    std::string take() { return std::move(out_); }

  private:
    void raw(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
    std::string out_;
};

class Reader {
  public:
    explicit Reader(const std::string& in) : in_(in) {}
    std::uint64_t u64() {
        std::uint64_t x;
        raw(&x, sizeof x);
        return x;
    }
    double f64() {
        double x;
        raw(&x, sizeof x);
        return x;
    }
    std::string str() {
        const std::size_t n = count(1);
        std::string s(in_.substr(pos_, n));
        pos_ += n;
        return s;
    }
    std::vector<double> vec() {
        std::vector<double> v(count(sizeof(double)));
        raw(v.data(), v.size() * sizeof(double));
        return v;
    }
    std::size_t count(std::size_t item) {
        const std::uint64_t n = u64();
        if (n > (in_.size() - pos_) / item)
            throw std::runtime_error("MPI: a run record is truncated");
        return static_cast<std::size_t>(n);
    }
    bool at_end() const { return pos_ == in_.size(); }

  private:
    void raw(void* p, std::size_t n) {
        if (in_.size() - pos_ < n) throw std::runtime_error("MPI: a run record is truncated");
        std::memcpy(p, in_.data() + pos_, n);
        pos_ += n;
    }
    const std::string& in_;
    std::size_t pos_ = 0;
};

}  // namespace

std::string pack_record(const RunRecord& rec) {
    Writer w;
    w.u64(rec.problem);
    w.u64(rec.algorithm);
    w.u64(rec.seed);
    w.u64(static_cast<std::uint64_t>(rec.status));
    const opt::Result& r = rec.result;
    w.str(r.algorithm);
    w.vec(r.best_x);
    w.f64(r.best_cost);
    w.u64(r.evaluations);
    w.f64(r.wall_time_s);
    w.u64(static_cast<std::uint64_t>(r.stop_reason));
    w.u64(r.names.size());
    for (const auto& n : r.names) w.str(n);
    w.u64(r.history.size());
    for (const auto& row : r.history) {
        w.u64(row.iteration);
        w.u64(row.evaluations);
        w.f64(row.wall_time_s);
        w.f64(row.best_cost);
        w.vec(row.best_x);
    }
    return w.take();
}

void unpack_record(const std::string& bytes, RunRecord& rec) {
    Reader in(bytes);
    rec.problem = in.u64();
    rec.algorithm = in.u64();
    rec.seed = in.u64();
    rec.status = static_cast<RunStatus>(in.u64());
    opt::Result& r = rec.result;
    r.algorithm = in.str();
    r.best_x = in.vec();
    r.best_cost = in.f64();
    r.evaluations = in.u64();
    r.wall_time_s = in.f64();
    r.stop_reason = static_cast<opt::StopReason>(in.u64());
    r.names.resize(in.count(8));
    for (auto& n : r.names) n = in.str();
    r.history.resize(in.count(40));
    for (auto& row : r.history) {
        row.iteration = in.u64();
        row.evaluations = in.u64();
        row.wall_time_s = in.f64();
        row.best_cost = in.f64();
        row.best_x = in.vec();
    }
    if (!in.at_end()) throw std::runtime_error("MPI: a run record has trailing bytes");
}

// ---------------------------------------------------------------------------------------------

#ifdef TUNER_WITH_MPI

bool built_with_mpi() { return true; }

namespace {

bool g_initialised_here = false;

void check(int rc, const char* what) {
    if (rc != MPI_SUCCESS)
        throw std::runtime_error(fmt::format("MPI: {} failed (error {})", what, rc));
}

int to_int(std::size_t n, const char* what) {
    if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        throw std::runtime_error(
            fmt::format("MPI: {} too large for one message ({} items)", what, n));
    return static_cast<int>(n);
}

bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

// A batch's header: what to do and how many gain vectors follow.
constexpr std::uint64_t kStop = 0, kEvaluate = 1;

}  // namespace

World init(int* argc, char*** argv) {
    if (!launched_by_mpi()) return {};
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
        int provided = 0;
        // Only the main thread calls MPI; the TBB workers never do.
        if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return {};
        g_initialised_here = true;
        // Errors come back as codes (and become exceptions) instead of killing the job silently.
        MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    }
    World w;
    MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &w.size);
    return w;
}

void finalize() {
    if (!g_initialised_here) return;
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (!finalised) MPI_Finalize();
}

int Phases::setup_done() {
    if (!world_.distributed() || phase_ != Phase::setup) return 0;
    // Two reductions: the lowest failing rank (size if none), then that rank's exit code.
    int mine = world_.size, lowest = world_.size;
    MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    phase_ = Phase::running;
    if (lowest == world_.size) return 0;
    int code = 0;
    MPI_Bcast(&code, 1, MPI_INT, lowest, MPI_COMM_WORLD);
    phase_ = Phase::done;
    return code;
}

void Phases::report(int exit_code, const std::string& line) {
    switch (phase_) {
        case Phase::setup: {
            // The other ranks are in setup_done() or here: meet them there.
            int mine = world_.rank, lowest = world_.size;
            MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
            int code = exit_code;
            MPI_Bcast(&code, 1, MPI_INT, lowest, MPI_COMM_WORLD);
            phase_ = Phase::done;
            if (lowest == world_.rank) std::fprintf(stderr, "%s\n", line.c_str());
            return;
        }
        case Phase::running:
            std::fprintf(stderr, "%s (rank %d of %d; ending the MPI job)\n", line.c_str(),
                         world_.rank, world_.size);
            std::fflush(stderr);
            MPI_Abort(MPI_COMM_WORLD, exit_code == 0 ? 1 : exit_code);
            std::exit(exit_code);
        case Phase::done:
            std::fprintf(stderr, "%s\n", line.c_str());
            return;
    }
}

Phases::Phases(const World& world, std::string program)
    : world_(world), program_(std::move(program)) {
    if (world_.distributed())
        set_error_reporter([this](int code, const std::string& line) { report(code, line); });
}

Phases::~Phases() {
    if (world_.distributed()) set_error_reporter({});
}

std::vector<double> DistributedEvaluator::evaluate_share(std::span<const double> gains,
                                                         std::size_t count) {
    const auto [begin, end] = share_of(count * engine_.plants(), world_.rank, world_.size);
    const auto per_plant = engine_.evaluate_plant_jobs(gains, count, begin, end);
    // A diverged plant travels as NaN: a real per-plant cost is never NaN (docs/model.md §6 makes a
    // non-finite step a divergence).
    std::vector<double> out(per_plant.size());
    for (std::size_t k = 0; k < out.size(); ++k)
        out[k] = per_plant[k] ? *per_plant[k] : std::numeric_limits<double>::quiet_NaN();
    return out;
}

void DistributedEvaluator::evaluate(std::span<const double> gains, std::span<double> costs) {
    if (!world_.distributed()) {
        engine_.evaluate(gains, costs);
        return;
    }
    const std::size_t count = costs.size();
    if (gains.size() != count * engine_.dimension())
        throw std::invalid_argument("DistributedEvaluator: gains and costs disagree in size");
    std::uint64_t header[2] = {kEvaluate, count};
    check(MPI_Bcast(header, 2, MPI_UINT64_T, 0, MPI_COMM_WORLD), "broadcast of a batch header");
    std::vector<double> batch(gains.begin(), gains.end());
    check(MPI_Bcast(batch.data(), to_int(batch.size(), "a batch"), MPI_DOUBLE, 0, MPI_COMM_WORLD),
          "broadcast of a batch");
    const std::vector<double> mine = evaluate_share(batch, count);
    const std::size_t jobs = count * engine_.plants();
    std::vector<int> counts(static_cast<std::size_t>(world_.size)), offsets(counts.size());
    for (int r = 0; r < world_.size; ++r) {
        const auto [b, e] = share_of(jobs, r, world_.size);
        counts[static_cast<std::size_t>(r)] = to_int(e - b, "a share");
        offsets[static_cast<std::size_t>(r)] = to_int(b, "a share");
    }
    std::vector<double> all(jobs);
    check(MPI_Gatherv(mine.data(), to_int(mine.size(), "a share"), MPI_DOUBLE, all.data(),
                      counts.data(), offsets.data(), MPI_DOUBLE, 0, MPI_COMM_WORLD),
          "gather of costs");
    std::vector<std::optional<double>> per_plant(jobs);
    for (std::size_t k = 0; k < jobs; ++k)
        if (!std::isnan(all[k])) per_plant[k] = all[k];
    CostEngine::penalise(engine_.finish_batch(per_plant, count), costs);
}

void DistributedEvaluator::serve() {
    for (;;) {
        std::uint64_t header[2] = {0, 0};
        check(MPI_Bcast(header, 2, MPI_UINT64_T, 0, MPI_COMM_WORLD), "broadcast of a batch header");
        if (header[0] == kStop) return;
        const std::size_t count = header[1];
        std::vector<double> batch(count * engine_.dimension());
        check(
            MPI_Bcast(batch.data(), to_int(batch.size(), "a batch"), MPI_DOUBLE, 0, MPI_COMM_WORLD),
            "broadcast of a batch");
        if (fault_injected(world_, "batch"))
            throw std::runtime_error("injected fault (TUNER_MPI_FAULT) while evaluating a batch");
        const std::vector<double> mine = evaluate_share(batch, count);
        check(MPI_Gatherv(mine.data(), to_int(mine.size(), "a share"), MPI_DOUBLE, nullptr, nullptr,
                          nullptr, MPI_DOUBLE, 0, MPI_COMM_WORLD),
              "gather of costs");
    }
}

void DistributedEvaluator::stop() {
    if (!world_.distributed() || stopped_) return;
    stopped_ = true;
    std::uint64_t header[2] = {kStop, 0};
    check(MPI_Bcast(header, 2, MPI_UINT64_T, 0, MPI_COMM_WORLD), "broadcast of stop");
}

void gather_runs(const World& world, std::vector<RunRecord>& runs) {
    if (!world.distributed()) return;
    // One message per rank: its records, each as a length and its bytes.
    std::string mine;
    if (!world.root())
        for (std::size_t i = 0; i < runs.size(); ++i) {
            if (!owns_run(world, i)) continue;
            const std::string rec = pack_record(runs[i]);
            const std::uint64_t n = rec.size();
            mine.append(reinterpret_cast<const char*>(&n), sizeof n);
            mine += rec;
        }
    int my_size = to_int(mine.size(), "the run records of a rank");
    std::vector<int> sizes(static_cast<std::size_t>(world.size)), offsets(sizes.size());
    check(MPI_Gather(&my_size, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD),
          "gather of record sizes");
    std::string all;
    if (world.root()) {
        std::size_t total = 0;
        for (std::size_t r = 0; r < sizes.size(); ++r) {
            offsets[r] = to_int(total, "the run records");
            total += static_cast<std::size_t>(sizes[r]);
        }
        all.resize(total);
    }
    check(MPI_Gatherv(mine.data(), my_size, MPI_BYTE, all.data(), sizes.data(), offsets.data(),
                      MPI_BYTE, 0, MPI_COMM_WORLD),
          "gather of run records");
    if (!world.root()) return;
    for (int r = 1; r < world.size; ++r) {
        std::size_t pos = static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]);
        const std::size_t end = pos + static_cast<std::size_t>(sizes[static_cast<std::size_t>(r)]);
        for (std::size_t i = static_cast<std::size_t>(r); i < runs.size();
             i += static_cast<std::size_t>(world.size)) {
            std::uint64_t n = 0;
            if (end - pos < sizeof n) throw std::runtime_error("MPI: run records are truncated");
            std::memcpy(&n, all.data() + pos, sizeof n);
            pos += sizeof n;
            if (end - pos < n) throw std::runtime_error("MPI: run records are truncated");
            unpack_record(all.substr(pos, n), runs[i]);
            pos += n;
        }
        if (pos != end) throw std::runtime_error("MPI: run records have trailing bytes");
    }
}

#else  // one process: nothing to communicate

bool built_with_mpi() { return false; }
World init(int*, char***) { return {}; }
void finalize() {}
Phases::Phases(const World& world, std::string program)
    : world_(world), program_(std::move(program)) {}
Phases::~Phases() = default;
int Phases::setup_done() { return 0; }
void Phases::report(int, const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }
std::vector<double> DistributedEvaluator::evaluate_share(std::span<const double>, std::size_t) {
    return {};
}
void DistributedEvaluator::evaluate(std::span<const double> gains, std::span<double> costs) {
    engine_.evaluate(gains, costs);
}
void DistributedEvaluator::serve() {}
void DistributedEvaluator::stop() {}
void gather_runs(const World&, std::vector<RunRecord>&) {}

#endif

}  // namespace pendulum::app::mpi
