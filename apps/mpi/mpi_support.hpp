#pragma once
// Optional scale-out over MPI (-DWITH_MPI=ON; README "Running on a cluster with MPI").
//
// tuner: rank 0 runs the optimiser. Every batch it asks for is sent to every rank; each rank
// evaluates a contiguous share of the batch's (gain vector × plant variant) jobs on its own TBB
// threads and sends the per-plant costs back, which rank 0 puts in job order and aggregates
// exactly as one process does. A job's cost does not depend on which process, thread or SIMD
// group ran it, so the result is bit-identical to one process. The messages are point-to-point
// (rank 0 to each rank and back), so rank 0 knows which rank has not answered.
//
// compare: whole runs are dealt to the ranks round-robin; each rank sends every run's record to
// rank 0 as soon as the run ends, and rank 0 writes the report.
//
// Failures: every rank parses and validates the same command line; then all ranks meet once
// (setup_done). If any rank failed, the lowest failing rank prints its one-line message and every
// rank exits with that rank's exit code (2 for bad input). A failure after that point, while
// other ranks may be waiting, prints its message and ends the whole job with MPI_Abort: a non-zero
// exit everywhere, never a hang.
//
// A lost rank (its process or host died): mpirun then stops the job by sending SIGTERM to the
// surviving ranks and SIGKILL a second later (OpenMPI's odls_base_sigkill_timeout). Rank 0 waits
// for an answer only a short grace after the signal (live ranks answer at once: they finish
// their share, or send their runs); a rank that stays silent is declared lost. Rank 0 then prints
// one line naming it and its host, does the lost rank's share of the batch itself (tuner: the
// batch completes bit-identically and the run stops there, as on Ctrl-C) or marks its unsent runs
// `lost` (compare), writes its output, and exits 1 without MPI_Finalize. Without any signal, a
// rank silent for TUNER_MPI_STALL_S seconds (default 60) is declared lost the same way.
//
// Without MPI (the default build) World is always {0, 1} and nothing here communicates.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/cost_engine.hpp"

namespace pendulum::app {
struct RunRecord;
struct RunSharing;
struct SuiteRun;
}  // namespace pendulum::app

namespace pendulum::app::mpi {

bool built_with_mpi();

struct World {
    int rank = 0;
    int size = 1;
    std::vector<std::string> hosts;  // each rank's host name (MPI_Get_processor_name)
    bool distributed() const { return size > 1; }
    bool root() const { return rank == 0; }
    std::string host(int r) const;
};

// Initialises MPI when built with it and started by an MPI launcher (mpirun sets OMPI_* / PMI_*
// variables); a plain `tuner` run stays a single process without touching MPI.
World init(int* argc, char*** argv);
// Finalises MPI if init started it and returns exit_code, for `return finalize(rc);` at the end
// of main on every rank. After a lost rank (lost()), it does not return: MPI_Finalize would wait
// for the dead rank, so it flushes the output and ends the process with exit code 1.
int finalize(int exit_code);
// True once this process declared a rank lost (it printed the line saying which).
bool lost();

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

// Test and benchmark hook: TUNER_MPI_DELAY_US=L (or set_emulated_latency) delivers every message
// of the distributed evaluator L µs after it was sent, as a link with that one-way latency would
// (the receiver waits until the sender's time stamp + L; all ranks of such a test run on one
// machine, so they share the monotonic clock). Unset: 0, no waiting.
double emulated_latency_s();
void set_emulated_latency(double seconds);

// The distributed batch objective (tuner). Construct on every rank with identical engines;
// `stop` is the SIGINT/SIGTERM flag (app_common.hpp's cancel_flag()).
class DistributedEvaluator {
  public:
    DistributedEvaluator(CostEngine& engine, const World& world,
                         const std::atomic<bool>* stop = nullptr);
    // Rank 0: one batch over all ranks; the costs, penalty included, as CostEngine::evaluate.
    // A rank found lost is never contacted again: rank 0 does its share from then on.
    void evaluate(std::span<const double> gains, std::span<double> costs);
    // Ranks > 0: evaluate shares of batches until rank 0 calls stop().
    void serve();
    // Rank 0: releases the serving ranks. Call once, after the last evaluate().
    void stop();

  private:
    std::vector<double> evaluate_jobs(std::span<const double> gains, std::size_t count,
                                      std::size_t begin, std::size_t end);
    CostEngine& engine_;
    World world_;
    const std::atomic<bool>* stop_;
    std::uint64_t batches_ = 0;
    bool stopped_ = false;
};

// Job range [begin, end) of `rank` among `size` ranks for `jobs` jobs: contiguous, in rank
// order, sizes differing by at most one.
std::pair<std::size_t, std::size_t> share_of(std::size_t jobs, int rank, int size);

// compare: run i belongs to rank i % size.
inline bool owns_run(const World& world, std::size_t i) {
    return static_cast<int>(i % static_cast<std::size_t>(world.size)) == world.rank;
}

// compare under mpirun: runs `suite_run` (which must call run_suite with sharing()) on a worker
// thread while this, the main thread, carries the run records: every rank > 0 sends each of its
// records as soon as the run ends (and a heartbeat every second), rank 0 collects them. Rank 0's
// SuiteRun has every run; a run whose rank was lost before sending it is marked RunStatus::lost.
class RunExchange {
  public:
    RunExchange(const World& world, const std::atomic<bool>* stop, std::size_t total_runs);
    ~RunExchange();
    RunExchange(const RunExchange&) = delete;
    RunExchange& operator=(const RunExchange&) = delete;
    RunSharing sharing();
    SuiteRun run(const std::function<SuiteRun()>& suite_run);

  private:
    struct State;
    World world_;
    const std::atomic<bool>* stop_;
    std::size_t total_runs_;
    std::shared_ptr<State> state_;
};

// A run record as bytes and back (exact: doubles travel as their bits). Exposed for tests.
std::string pack_record(const RunRecord& record);
void unpack_record(const std::string& bytes, RunRecord& record);

}  // namespace pendulum::app::mpi
