#pragma once
// Optional scale-out over MPI (-DWITH_MPI=ON; README "Running on a cluster with MPI").
//
// tuner: rank 0 runs the optimiser. Every batch it asks for is broadcast; each rank evaluates a
// contiguous share of the batch's (gain vector × plant variant) jobs on its own TBB threads, and
// the per-plant costs are gathered in rank order, i.e. in job order, then aggregated on rank 0
// exactly as one process aggregates them. A job's cost does not depend on which process, thread or
// SIMD group ran it, so the result is bit-identical to one process.
//
// compare: whole runs are dealt to the ranks round-robin and their records gathered on rank 0,
// which writes the report.
//
// Failures: every rank parses and validates the same command line; then all ranks meet once
// (setup_done). If any rank failed, the lowest failing rank prints its one-line message and every
// rank exits with that rank's exit code (2 for bad input). A failure after that point, while
// other ranks may be waiting in a collective, prints its message and ends the whole job with
// MPI_Abort: a non-zero exit everywhere, never a hang.
//
// Without MPI (the default build) World is always {0, 1} and nothing here communicates.
#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/cost_engine.hpp"

namespace pendulum::app {
struct RunRecord;
}

namespace pendulum::app::mpi {

bool built_with_mpi();

struct World {
    int rank = 0;
    int size = 1;
    bool distributed() const { return size > 1; }
    bool root() const { return rank == 0; }
};

// Initialises MPI when built with it and started by an MPI launcher (mpirun sets OMPI_* / PMI_*
// variables); a plain `tuner` run stays a single process without touching MPI.
World init(int* argc, char*** argv);
// Finalises MPI if init started it. Call once, at the end of main, on every rank.
void finalize();

// The failure protocol above, for one program run. Construct after init(); in a distributed run
// it routes run_guarded's error line (app_common.hpp) through report().
class Phases {
  public:
    Phases(const World& world, std::string program);
    ~Phases();
    Phases(const Phases&) = delete;
    Phases& operator=(const Phases&) = delete;

    // Collective, once per run, when this rank's set-up succeeded. Returns 0 when every rank's
    // did; otherwise the exit code of the failing rank (which printed the message).
    int setup_done();
    // After this, an error is this rank's alone again (no other rank waits on it).
    void run_done() { phase_ = Phase::done; }
    // Prints (or not) the error line and, while running, aborts the job.
    void report(int exit_code, const std::string& line);

  private:
    enum class Phase { setup, running, done };
    World world_;
    std::string program_;
    Phase phase_ = Phase::setup;
};

// For tests of the failure protocol: TUNER_MPI_FAULT="setup:R" makes rank R fail its set-up
// with bad input; "batch:R" makes rank R throw while evaluating its first batch.
bool fault_injected(const World& world, const char* phase);

// The distributed batch objective (tuner). Construct on every rank with identical engines.
class DistributedEvaluator {
  public:
    DistributedEvaluator(CostEngine& engine, const World& world) : engine_(engine), world_(world) {}
    // Rank 0: one batch over all ranks; the costs, penalty included, as CostEngine::evaluate.
    void evaluate(std::span<const double> gains, std::span<double> costs);
    // Ranks > 0: evaluate shares of batches until rank 0 calls stop().
    void serve();
    // Rank 0: releases the serving ranks. Call once, after the last evaluate().
    void stop();

  private:
    std::vector<double> evaluate_share(std::span<const double> gains, std::size_t count);
    CostEngine& engine_;
    World world_;
    bool stopped_ = false;
};

// Job range [begin, end) of `rank` among `size` ranks for `jobs` jobs: contiguous, in rank
// order, sizes differing by at most one.
std::pair<std::size_t, std::size_t> share_of(std::size_t jobs, int rank, int size);

// compare: run i belongs to rank i % size.
inline bool owns_run(const World& world, std::size_t i) {
    return static_cast<int>(i % static_cast<std::size_t>(world.size)) == world.rank;
}
// Collective: every rank's own records travel to rank 0 (which then holds all of them).
void gather_runs(const World& world, std::vector<RunRecord>& runs);

// A run record as bytes and back (exact: doubles travel as their bits). Exposed for tests.
std::string pack_record(const RunRecord& record);
void unpack_record(const std::string& bytes, RunRecord& record);

}  // namespace pendulum::app::mpi
