#include "core/batch_rollout.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "core/batch_kernel.hpp"
#include "core/rollout_setup.hpp"

namespace pendulum {

namespace {

bool cpu_has_avx2() {
#if defined(PENDULUM_HAVE_AVX2_KERNEL) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();                   // needed if this first runs from a static initialiser
    return __builtin_cpu_supports("avx2");  // also checks that the OS saves the AVX state
#else
    return false;
#endif
}

bool cpu_has_avx512() {
#if defined(PENDULUM_HAVE_AVX512_KERNEL) && (defined(__x86_64__) || defined(__i386__))
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
#else
    return false;
#endif
}

BatchKernel kernel_for(SimdTarget target) {
#if defined(PENDULUM_HAVE_AVX512_KERNEL)
    if (target == SimdTarget::avx512) return batch_kernel_avx512();
#endif
#if defined(PENDULUM_HAVE_AVX2_KERNEL)
    if (target == SimdTarget::avx2) return batch_kernel_avx2();
#endif
    if (target != SimdTarget::generic)
        throw std::invalid_argument("rollout_batch: SIMD target not available in this build");
    return batch_kernel_generic();
}

}  // namespace

std::string_view simd_target_name(SimdTarget target) {
    switch (target) {
        case SimdTarget::generic:
            return "generic";
        case SimdTarget::avx2:
            return "avx2";
        case SimdTarget::avx512:
            return "avx512";
    }
    return "?";
}

const std::vector<SimdTarget>& available_simd_targets() {
    static const std::vector<SimdTarget> targets = [] {
        std::vector<SimdTarget> t{SimdTarget::generic};
        if (cpu_has_avx2()) t.push_back(SimdTarget::avx2);
        if (cpu_has_avx512()) t.push_back(SimdTarget::avx512);
        return t;
    }();
    return targets;
}

SimdTarget default_simd_target() {
    static const SimdTarget best = available_simd_targets().back();
    return best;
}

int batch_width(SimdTarget target) { return kernel_for(target).width; }

namespace {

// A group's early-stop checks (kernel_types.hpp's EarlyStop): lane i holds job job_of(i) (< 0:
// padding or idle, never checked), a vector's jobs in neighbouring lanes; each lane gets its
// vector's threshold and the lane where its vector starts. False when no lane has a finite
// threshold (the group is then never checked).
template <class JobOf>
bool group_checks(const BatchEarlyStop& early, int width, JobOf job_of, EarlyStop& into) {
    bool any = false;
    for (int i = 0; i < width; ++i) {
        into.first[i] = -1;
        into.threshold[i] = __builtin_inf();
        const std::ptrdiff_t j = job_of(i);
        if (j < 0) continue;
        const std::size_t u = static_cast<std::size_t>(j);
        const std::ptrdiff_t before = i > 0 ? job_of(i - 1) : -1;
        into.first[i] =
            before >= 0 && early.vector[static_cast<std::size_t>(before)] == early.vector[u]
                ? into.first[i - 1]
                : i;
        into.threshold[i] = early.threshold[u];
        any = any || early.threshold[u] < __builtin_inf();
    }
    return any;
}

}  // namespace

void rollout_batch(const Scenario& scenario, ControllerKind controller,
                   std::span<const RolloutJob> jobs, std::span<RolloutResult> results,
                   SimdTarget target, MetricMask wanted, const BatchEarlyStop* early) {
    controller_info(controller);  // throws for an unknown kind
    if (results.size() != jobs.size())
        throw std::invalid_argument("rollout_batch: one result per job");
    const BatchKernel kernel = kernel_for(target);
    const std::size_t width = static_cast<std::size_t>(kernel.width);
    if (width > kMaxBatchWidth)
        throw std::logic_error("rollout_batch: kernel wider than kMaxBatchWidth");
    const RolloutProblem problem(scenario, wanted);
    LaneSpec lanes[kMaxBatchWidth];
    LaneOutcome outcomes[kMaxBatchWidth];
    const RolloutSetup& setup = problem.setup();
    std::vector<double> ring;  // the sensor's delay line, one for every group in turn
    if (setup.sensed && setup.delay > 0)
        ring.resize(static_cast<std::size_t>(2 * setup.delay) * width);
    for (std::size_t first = 0; first < jobs.size(); first += width) {
        const std::size_t count = std::min(width, jobs.size() - first);
        for (std::size_t i = 0; i < width; ++i) {
            const RolloutJob& job = jobs[first + std::min(i, count - 1)];  // pad: repeat the last
            lanes[i] = lane_spec(scenario, job.gains, *job.plant);
        }
        // A group with no finite threshold is never checked.
        const EarlyStop* group_early = nullptr;
        EarlyStop es{};
        if (early) {
            es = early->cost;
            const auto job_of = [&](int i) {  // padding lanes are never checked
                const auto u = static_cast<std::size_t>(i);
                return u < count ? static_cast<std::ptrdiff_t>(first + u) : std::ptrdiff_t{-1};
            };
            if (group_checks(*early, static_cast<int>(width), job_of, es)) group_early = &es;
        }
        kernel.rollout(controller, setup, lanes, outcomes, ring.data(), group_early);
        for (std::size_t i = 0; i < count; ++i)
            results[first + i] = rollout_result(outcomes[i], problem.setup().metrics);
    }
}

namespace {

// One group of the merged rollout: its kernel state, and which job each lane runs (−1: idle).
struct MergeGroup {
    GroupState state;
    std::vector<double> ring;
    int job[kMaxBatchWidth];
    int running;  // lanes with a job
    std::size_t pool_slot;
    // Set when handed to another shard (MergeShare): where it is, its checks, its results.
    std::int64_t k;
    EarlyStop es;
    bool checked;
    RolloutResult* results;
};

}  // namespace

struct MergeShare::Impl {
    std::mutex mutex;
    std::condition_variable wake;  // a group offered, or no shard left that could offer one
    std::vector<std::unique_ptr<MergeGroup>> offered;
    int waiting = 0;  // shards out of work, waiting for a group nobody has promised them yet
    int running = 0;  // shards that may still hand a group over (two of their own or more)
    std::atomic<int> waiting_hint{0};
    std::size_t handed = 0;
};

MergeShare::MergeShare() : impl_(std::make_unique<Impl>()) {}
MergeShare::~MergeShare() = default;

std::size_t MergeShare::groups_handed() const {
    const std::lock_guard lock(impl_->mutex);
    return impl_->handed;
}

namespace {

// Copies lane `from` of `src` to lane `to` of `dst`: everything the kernel keeps per lane.
void copy_lane(MergeGroup& dst, int to, const MergeGroup& src, int from, std::int64_t ring_slots,
               int width) {
    GroupState& d = dst.state;
    const GroupState& s = src.state;
    for (int j = 0; j < kMaxGains; ++j) d.gains[j][to] = s.gains[j][from];
    d.km[to] = s.km[from];
    d.C[to] = s.C[from];
    d.mdg[to] = s.mdg[from];
    d.J[to] = s.J[from];
    d.theta[to] = s.theta[from];
    d.omega[to] = s.omega[from];
    for (int j = 0; j < kMaxLawStates; ++j) d.x[j][to] = s.x[j][from];
    for (int j = 0; j < kMetricLaneValues; ++j) d.metrics[j][to] = s.metrics[j][from];
    d.out[to] = s.out[from];
    d.idle[to] = s.idle[from];
    for (std::int64_t r = 0; r < 2 * ring_slots; ++r)  // θ and θ̇ of every slot of the delay line
        dst.ring[static_cast<std::size_t>(r * width + to)] =
            src.ring[static_cast<std::size_t>(r * width + from)];
    dst.job[to] = src.job[from];
}

void set_spec(GroupState& g, int lane, const LaneSpec& spec) {
    for (int j = 0; j < kMaxGains; ++j) g.gains[j][lane] = spec.gains[j];
    g.km[lane] = spec.km;
    g.C[lane] = spec.C;
    g.mdg[lane] = spec.mdg;
    g.J[lane] = spec.J;
}

}  // namespace

bool rollout_batch_merged(const Scenario& scenario, ControllerKind controller,
                          std::span<const RolloutJob> jobs, std::span<RolloutResult> results,
                          const BatchEarlyStop& early, int chunk_checks, SimdTarget target,
                          MetricMask wanted, const std::atomic<bool>* cancel, MergeShare* share) {
    controller_info(controller);  // throws for an unknown kind
    if (results.size() != jobs.size())
        throw std::invalid_argument("rollout_batch_merged: one result per job");
    if (early.vector.size() != jobs.size() || early.threshold.size() != jobs.size())
        throw std::invalid_argument("rollout_batch_merged: one vector and threshold per job");
    if (chunk_checks < 1 || early.cost.every < 1)
        throw std::invalid_argument("rollout_batch_merged: chunks of at least one check");
    const BatchKernel kernel = kernel_for(target);
    const int width = kernel.width;
    if (width > kMaxBatchWidth)
        throw std::logic_error("rollout_batch_merged: kernel wider than kMaxBatchWidth");
    const RolloutProblem problem(scenario, wanted);
    const RolloutSetup& setup = problem.setup();
    if (setup.continuous) throw std::invalid_argument("rollout_batch_merged: zoh only");
    if (jobs.empty()) return true;
    const std::int64_t ring_slots = setup.sensed ? setup.delay : 0;
    const std::size_t ring_size = static_cast<std::size_t>(2 * ring_slots * width);

    // The vectors, as runs of jobs, placed in order; a vector never straddles two groups. The
    // groups' storage stays with the thread for its next batch (a group is ~7 KB: allocating
    // and freeing them every batch cost page faults).
    // A group handed to another shard takes its storage along (the pool gets a new one).
    thread_local std::vector<std::unique_ptr<MergeGroup>> pool;
    std::vector<MergeGroup*> groups;
    const auto new_group = [&]() -> MergeGroup& {
        if (pool.size() == groups.size()) pool.push_back(nullptr);
        auto& slot = pool[groups.size()];
        if (!slot) slot = std::make_unique<MergeGroup>();
        slot->pool_slot = groups.size();
        MergeGroup& g = *groups.emplace_back(slot.get());
        g.ring.assign(ring_size, 0.0);
        g.state.ring = g.ring.data();
        for (int i = 0; i < width; ++i) {
            g.job[i] = -1;
            g.state.idle[i] = 1.0;
        }
        g.running = 0;
        return g;
    };
    for (std::size_t begin = 0; begin < jobs.size();) {
        std::size_t end = begin + 1;
        while (end < jobs.size() && early.vector[end] == early.vector[begin]) ++end;
        const int n = static_cast<int>(end - begin);
        if (n > width)
            throw std::invalid_argument("rollout_batch_merged: a vector wider than a group");
        if (groups.empty() || groups.back()->running + n > width) new_group();
        MergeGroup& g = *groups.back();
        for (int i = 0; i < n; ++i) {
            const int lane = g.running + i;
            const RolloutJob& job = jobs[begin + static_cast<std::size_t>(i)];
            set_spec(g.state, lane, lane_spec(scenario, job.gains, *job.plant));
            g.job[lane] = static_cast<int>(begin) + i;
            g.state.idle[lane] = 0.0;
        }
        g.running += n;
        begin = end;
    }
    for (MergeGroup* g : groups)  // idle lanes run a copy of the first (never checked, dropped)
        for (int i = g->running; i < width; ++i) {
            copy_lane(*g, i, *g, 0, 0, width);
            g->job[i] = -1;
            g->state.idle[i] = 1.0;
        }

    // A chunk is one check long after a round in which a lane ended, else twice the last one,
    // up to chunk_checks: where lanes rarely end early, the groups' set-up is paid less often.
    int checks = 1;
    EarlyStop chunk_es = early.cost;
    // A group's checks: its vectors' thresholds, lanes of one vector side by side. False: none.
    const auto checks_of = [&](const MergeGroup& g, EarlyStop& into) {
        return group_checks(
            early, width, [&g](int i) { return static_cast<std::ptrdiff_t>(g.job[i]); }, into);
    };
    MergeShare::Impl* const sh = share ? &share->impl() : nullptr;
    // Counted while it may hand a group over: from the start if it has two or more, until it has
    // fewer (they never grow), or it leaves by an exception (no shard waits on it for ever).
    struct Running {
        MergeShare::Impl* sh;
        explicit Running(MergeShare::Impl* s) : sh(s) {
            if (!sh) return;
            const std::lock_guard lock(sh->mutex);
            ++sh->running;
        }
        void end() {
            if (!sh) return;
            {
                const std::lock_guard lock(sh->mutex);
                --sh->running;
            }
            sh->wake.notify_all();
            sh = nullptr;
        }
        ~Running() { end(); }
        Running(const Running&) = delete;
        Running& operator=(const Running&) = delete;
    } running(groups.size() >= 2 ? sh : nullptr);
    bool cancelled = false;
    for (std::int64_t k0 = 0; !groups.empty();) {
        if (cancel && cancel->load(std::memory_order_relaxed)) {
            cancelled = true;
            break;
        }
        // A shard out of work waits: hand it the group with the most running lanes, to run on
        // its own to the end.
        if (sh && groups.size() >= 2 && sh->waiting_hint.load(std::memory_order_relaxed) > 0) {
            const std::lock_guard lock(sh->mutex);
            if (sh->waiting > 0) {
                sh->waiting_hint.store(--sh->waiting, std::memory_order_relaxed);
                std::size_t give = 0;
                for (std::size_t g = 1; g < groups.size(); ++g)
                    if (groups[g]->running > groups[give]->running) give = g;
                MergeGroup& g = *groups[give];
                g.k = k0;
                g.es = early.cost;
                g.checked = checks_of(g, g.es);
                g.results = results.data();
                sh->offered.push_back(std::move(pool[g.pool_slot]));
                ++sh->handed;
                sh->wake.notify_one();
                groups.erase(groups.begin() + static_cast<std::ptrdiff_t>(give));
            }
        }
        const std::int64_t span = early.cost.every * checks;
        const std::int64_t k1 = k0 == 0 ? span + 1 : k0 + span;  // just after a check
        for (MergeGroup* p : groups) {
            const bool any = checks_of(*p, chunk_es);
            kernel.rollout_chunk(controller, setup, p->state, k0, k1, any ? &chunk_es : nullptr);
        }
        // The lanes done (diverged, abandoned, or at N) leave their groups.
        bool ended = false;
        for (MergeGroup* p : groups)
            for (int i = 0; i < width; ++i) {
                MergeGroup& g = *p;
                const int j = g.job[i];
                if (j < 0) continue;
                const LaneOutcome& o = g.state.out[i];
                if (!(o.diverged || o.abandoned_at >= 0 || g.state.reached_end)) continue;
                results[static_cast<std::size_t>(j)] = rollout_result(o, setup.metrics);
                g.job[i] = -1;
                g.state.idle[i] = 1.0;
                --g.running;
                ended = true;
            }
        checks = ended ? 1 : std::min(2 * checks, chunk_checks);
        std::erase_if(groups, [](const MergeGroup* g) { return g->running == 0; });
        // An idle lane runs a copy of a running one: a lane left where it ended (a pendulum
        // spinning towards the divergence box, its sines off the fast path) would slow the group.
        for (MergeGroup* p : groups) {
            MergeGroup& g = *p;
            if (g.running == width) continue;
            int model = 0;
            while (g.job[model] < 0) ++model;
            for (int i = 0; i < width; ++i)
                if (g.job[i] < 0 && g.state.idle[i] > 0.5 &&
                    g.state.theta[i] != g.state.theta[model]) {
                    copy_lane(g, i, g, model, ring_slots, width);
                    g.job[i] = -1;
                    g.state.idle[i] = 1.0;
                }
        }
        // While the running lanes fit fewer groups, move the emptiest group's vectors into free
        // runs of lanes elsewhere (a vector's lanes side by side).
        for (;;) {
            int total = 0;
            for (const MergeGroup* g : groups) total += g->running;
            if (groups.size() <= static_cast<std::size_t>((total + width - 1) / width)) break;
            std::size_t src = 0;
            for (std::size_t g = 1; g < groups.size(); ++g)
                if (groups[g]->running < groups[src]->running) src = g;
            // plan: each vector of src to a free run of another group
            struct Move {
                int from, count;
                std::size_t group;
                int to;
            };
            std::vector<Move> plan;
            std::vector<std::array<bool, kMaxBatchWidth>> taken(groups.size());
            for (std::size_t g = 0; g < groups.size(); ++g)
                for (int i = 0; i < width; ++i) taken[g][i] = groups[g]->job[i] >= 0;
            bool fits = true;
            MergeGroup& s = *groups[src];
            for (int i = 0; i < width && fits;) {
                if (s.job[i] < 0) {
                    ++i;
                    continue;
                }
                int n = 1;
                while (i + n < width && s.job[i + n] >= 0 &&
                       early.vector[static_cast<std::size_t>(s.job[i + n])] ==
                           early.vector[static_cast<std::size_t>(s.job[i])])
                    ++n;
                bool placed = false;
                for (std::size_t g = 0; g < groups.size() && !placed; ++g) {
                    if (g == src) continue;
                    for (int to = 0; to + n <= width && !placed; ++to) {
                        bool free = true;
                        for (int l = 0; l < n && free; ++l) free = !taken[g][to + l];
                        if (!free) continue;
                        for (int l = 0; l < n; ++l) taken[g][to + l] = true;
                        plan.push_back({i, n, g, to});
                        placed = true;
                    }
                }
                fits = placed;
                i += n;
            }
            if (!fits) break;
            for (const Move& m : plan) {
                MergeGroup& d = *groups[m.group];
                for (int l = 0; l < m.count; ++l)
                    copy_lane(d, m.to + l, s, m.from + l, ring_slots, width);
                d.running += m.count;
            }
            groups.erase(groups.begin() + static_cast<std::ptrdiff_t>(src));
        }
        if (groups.size() < 2) running.end();
        k0 = k1;
    }
    running.end();
    if (!sh || cancelled) return !cancelled;
    // Out of work: run the groups other shards hand over, until no shard runs its own.
    std::unique_lock lock(sh->mutex);
    sh->waiting_hint.store(++sh->waiting, std::memory_order_relaxed);
    for (;;) {
        if (!sh->offered.empty()) {
            const std::unique_ptr<MergeGroup> g = std::move(sh->offered.back());
            sh->offered.pop_back();
            lock.unlock();
            kernel.rollout_chunk(controller, setup, g->state, g->k, setup.steps + 1,
                                 g->checked ? &g->es : nullptr);
            for (int i = 0; i < width; ++i)
                if (g->job[i] >= 0)
                    g->results[g->job[i]] = rollout_result(g->state.out[i], setup.metrics);
            lock.lock();
            sh->waiting_hint.store(++sh->waiting, std::memory_order_relaxed);
            continue;
        }
        if (sh->running == 0) break;
        // A short spin (a group handed over soon starts at once), then sleep: on a loaded
        // machine a spinning thread would take the core from the shard it waits for.
        const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(20);
        while (sh->offered.empty() && sh->running > 0 && std::chrono::steady_clock::now() < until) {
            lock.unlock();
            std::this_thread::yield();
            lock.lock();
        }
        sh->wake.wait(lock, [&] { return !sh->offered.empty() || sh->running == 0; });
    }
    sh->waiting_hint.store(--sh->waiting, std::memory_order_relaxed);
    return true;
}

}  // namespace pendulum
