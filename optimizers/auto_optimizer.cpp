#include "optimizers/auto_optimizer.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "optimizers/rng.hpp"

namespace opt {

namespace {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

// Standard normal numbers from the project's generator (Box-Muller, written out so that the
// results do not depend on the standard library's distributions).
class Normal {
  public:
    explicit Normal(Rng& rng) : rng_(rng) {}
    double operator()() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        const double u1 = 1.0 - rng_.uniform();  // (0, 1]
        const double u2 = rng_.uniform();
        const double r = std::sqrt(-2.0 * std::log(u1));
        const double a = 2.0 * std::numbers::pi * u2;
        spare_ = r * std::sin(a);
        has_spare_ = true;
        return r * std::cos(a);
    }

  private:
    Rng& rng_;
    double spare_ = 0;
    bool has_spare_ = false;
};

// A view of the box as the unit cube: per gain linear, or logarithmic for a box that spans
// decades (x = (lo + s)·r^u − s with r = (hi + s)/(lo + s); s > 0 only when lo is 0 or nearly,
// putting the floor of the log scale at log_floor·hi).
struct View {
    std::vector<double> lo, hi, shift, ratio_log;
    std::vector<bool> log;

    View(const Problem& p, bool use_log, double log_span, double log_floor) {
        const std::size_t d = p.dimension();
        lo = p.lower;
        hi = p.upper;
        shift.assign(d, 0.0);
        ratio_log.assign(d, 0.0);
        log.assign(d, false);
        for (std::size_t j = 0; j < d; ++j) {
            if (!use_log || !(lo[j] >= 0) || !(hi[j] >= log_span * lo[j])) continue;
            shift[j] = std::max(0.0, log_floor * hi[j] - lo[j]);
            ratio_log[j] = std::log((hi[j] + shift[j]) / (lo[j] + shift[j]));
            log[j] = true;
        }
    }
    bool any_log() const { return std::find(log.begin(), log.end(), true) != log.end(); }

    // u is clipped to [0, 1] first; the faces map onto the bounds exactly.
    double to_x(std::size_t j, double u) const {
        if (!(u > 0)) return lo[j];
        if (!(u < 1)) return hi[j];
        if (!log[j]) return lo[j] + (hi[j] - lo[j]) * u;
        return std::clamp((lo[j] + shift[j]) * std::exp(ratio_log[j] * u) - shift[j], lo[j], hi[j]);
    }
    double to_u(std::size_t j, double x) const {
        if (!log[j]) return (x - lo[j]) / (hi[j] - lo[j]);
        return std::clamp(std::log((x + shift[j]) / (lo[j] + shift[j])) / ratio_log[j], 0.0, 1.0);
    }
};

struct Point {
    std::vector<double> x;
    double f;
};

// The evaluations the method may still spend, phase by phase, on top of the session's own rules.
class Spender {
  public:
    Spender(Session& s) : s_(s), end_(s.evaluations() + s.remaining()) {}
    std::uint64_t end() const { return end_; }
    std::uint64_t left(std::uint64_t phase_end) const {
        const std::uint64_t e = std::min(phase_end, end_);
        return s_.evaluations() >= e ? 0 : e - s_.evaluations();
    }
    // Evaluates up to n rows of x (row-major, original coordinates) within phase_end; returns
    // how many were evaluated.
    std::size_t evaluate(std::vector<double>& x, std::vector<double>& f, std::size_t n,
                         std::uint64_t phase_end) {
        const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(n, left(phase_end)));
        if (k == 0) return 0;
        const std::size_t d = s_.dimension();
        return s_.evaluate(std::span<const double>(x.data(), k * d),
                           std::span<double>(f.data(), k));
    }
    Session& session() { return s_; }

  private:
    Session& s_;
    std::uint64_t end_;
};

// One CMA-ES run (Hansen's standard parameters) in the unit cube of a view. It proposes a
// generation (ask) and learns from its values (tell); several runs share one batch. Points
// outside the cube are evaluated at their projection onto it and ranked with a penalty on the
// distance, so a run can settle on a face of the box; the mean is kept in the cube.
class CmaRun {
  public:
    CmaRun(std::size_t view, const std::vector<double>& start, double sigma0, std::size_t lambda,
           const AutoOptions& o)
        : view_(view), n_(start.size()), lambda_(lambda), mu_(lambda / 2), sigma_(sigma0), o_(o) {
        const auto N = static_cast<Eigen::Index>(n_);
        const double nd = static_cast<double>(n_);
        w_.resize(static_cast<Eigen::Index>(mu_));
        for (std::size_t i = 0; i < mu_; ++i)
            w_[static_cast<Eigen::Index>(i)] =
                std::log(static_cast<double>(mu_) + 0.5) - std::log(static_cast<double>(i + 1));
        w_ /= w_.sum();
        mueff_ = 1.0 / w_.squaredNorm();
        cc_ = (4.0 + mueff_ / nd) / (nd + 4.0 + 2.0 * mueff_ / nd);
        cs_ = (mueff_ + 2.0) / (nd + mueff_ + 5.0);
        c1_ = 2.0 / ((nd + 1.3) * (nd + 1.3) + mueff_);
        cmu_ = std::min(1.0 - c1_,
                        2.0 * (mueff_ - 2.0 + 1.0 / mueff_) / ((nd + 2.0) * (nd + 2.0) + mueff_));
        damps_ = 1.0 + 2.0 * std::max(0.0, std::sqrt((mueff_ - 1.0) / (nd + 1.0)) - 1.0) + cs_;
        chin_ = std::sqrt(nd) * (1.0 - 1.0 / (4.0 * nd) + 1.0 / (21.0 * nd * nd));
        mean_ = Eigen::Map<const Vec>(start.data(), N);
        C_ = Mat::Identity(N, N);
        B_ = Mat::Identity(N, N);
        D_ = Vec::Ones(N);
        pc_ = Vec::Zero(N);
        ps_ = Vec::Zero(N);
        y_.resize(N, static_cast<Eigen::Index>(lambda_));
        penalty_.resize(lambda_);
        window_ =
            10 + static_cast<std::size_t>(std::ceil(30.0 * nd / static_cast<double>(lambda_)));
    }

    std::size_t view() const { return view_; }
    std::size_t lambda() const { return lambda_; }
    bool done() const { return done_; }
    double best() const { return best_f_; }
    const std::vector<double>& best_x() const { return best_x_; }
    std::uint64_t evaluations() const { return evaluations_; }
    std::vector<double> mean() const { return {mean_.data(), mean_.data() + mean_.size()}; }

    // Appends lambda points (original coordinates) to x.
    void ask(const View& view, Normal& normal, std::vector<double>& x) {
        const auto N = static_cast<Eigen::Index>(n_);
        Vec z(N);
        for (std::size_t k = 0; k < lambda_; ++k) {
            const auto K = static_cast<Eigen::Index>(k);
            for (Eigen::Index j = 0; j < N; ++j) z[j] = normal();
            y_.col(K) = B_ * (D_.asDiagonal() * z);
            const Vec u = mean_ + sigma_ * y_.col(K);
            double dist2 = 0;
            for (Eigen::Index j = 0; j < N; ++j) {
                const double cj = std::clamp(u[j], 0.0, 1.0);
                dist2 += (u[j] - cj) * (u[j] - cj);
                x.push_back(view.to_x(static_cast<std::size_t>(j), cj));
            }
            penalty_[k] = dist2;
        }
    }

    // The values of the last ask's points (x: those points); `complete`: all were evaluated.
    void tell(const double* x, const double* f, std::size_t evaluated) {
        evaluations_ += evaluated;
        for (std::size_t k = 0; k < evaluated; ++k)
            if (f[k] < best_f_) {
                best_f_ = f[k];
                best_x_.assign(x + k * n_, x + (k + 1) * n_);
            }
        if (evaluated < lambda_) {
            done_ = true;
            return;
        }
        const auto N = static_cast<Eigen::Index>(n_);
        const double nd = static_cast<double>(n_);
        // Rank by value plus a penalty on the distance outside the cube, scaled by the
        // generation's median |value| so that it is scale-free.
        std::vector<double> sorted(f, f + lambda_);
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(lambda_ / 2),
                         sorted.end());
        const double scale = std::abs(sorted[lambda_ / 2]);
        std::vector<double> rank_value(lambda_);
        for (std::size_t k = 0; k < lambda_; ++k) rank_value[k] = f[k] + scale * penalty_[k];
        std::vector<std::size_t> order(lambda_);
        std::iota(order.begin(), order.end(), std::size_t{0});
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
            return rank_value[a] < rank_value[b];
        });

        const Vec old_mean = mean_;
        Vec ymean = Vec::Zero(N);
        for (std::size_t i = 0; i < mu_; ++i)
            ymean += w_[static_cast<Eigen::Index>(i)] * y_.col(static_cast<Eigen::Index>(order[i]));
        mean_ = old_mean + sigma_ * ymean;
        for (Eigen::Index j = 0; j < N; ++j) mean_[j] = std::clamp(mean_[j], 0.0, 1.0);
        const Vec step = (mean_ - old_mean) / sigma_;

        const Vec invsqrt_step = B_ * (D_.cwiseInverse().asDiagonal() * (B_.transpose() * step));
        ps_ = (1.0 - cs_) * ps_ + std::sqrt(cs_ * (2.0 - cs_) * mueff_) * invsqrt_step;
        const double ps_norm = ps_.norm();
        ++generation_;
        const double gen_factor = 1.0 - std::pow(1.0 - cs_, 2.0 * static_cast<double>(generation_));
        const bool hsig = ps_norm / std::sqrt(gen_factor) / chin_ < 1.4 + 2.0 / (nd + 1.0);
        pc_ = (1.0 - cc_) * pc_ + (hsig ? std::sqrt(cc_ * (2.0 - cc_) * mueff_) : 0.0) * step;
        Mat rank_mu = Mat::Zero(N, N);
        for (std::size_t i = 0; i < mu_; ++i) {
            const Vec yi = y_.col(static_cast<Eigen::Index>(order[i]));
            rank_mu += w_[static_cast<Eigen::Index>(i)] * (yi * yi.transpose());
        }
        C_ = (1.0 - c1_ - cmu_) * C_ +
             c1_ * (pc_ * pc_.transpose() + (hsig ? 0.0 : cc_ * (2.0 - cc_)) * C_) + cmu_ * rank_mu;
        sigma_ *= std::exp((cs_ / damps_) * (ps_norm / chin_ - 1.0));
        // A flat generation (e.g. every point diverged and got the same penalty): widen.
        if (f[order[0]] == f[order[std::min(lambda_ - 1, lambda_ / 2 + lambda_ / 4)]])
            sigma_ *= std::exp(0.2 + cs_ / damps_);
        sigma_ = std::min(sigma_, 1.0);

        C_ = 0.5 * (C_ + C_.transpose());
        Eigen::SelfAdjointEigenSolver<Mat> eig(C_);
        if (eig.info() != Eigen::Success) {
            done_ = true;
            return;
        }
        B_ = eig.eigenvectors();
        D_ = eig.eigenvalues().cwiseMax(1e-300).cwiseSqrt();

        // Ends: the step is negligible, the covariance degenerate, or the run stagnates.
        history_.push_back(best_f_);
        if (sigma_ * D_.maxCoeff() < o_.step_tolerance || D_.maxCoeff() > 1e7 * D_.minCoeff())
            done_ = true;
        if (history_.size() > window_) {
            const double then = history_[history_.size() - 1 - window_];
            if (then - best_f_ <= o_.stagnation_rel * std::abs(best_f_)) done_ = true;
        }
    }

  private:
    std::size_t view_, n_, lambda_, mu_;
    double sigma_;
    const AutoOptions& o_;
    Vec w_;
    double mueff_ = 0, cc_ = 0, cs_ = 0, c1_ = 0, cmu_ = 0, damps_ = 0, chin_ = 0;
    Vec mean_, D_, pc_, ps_;
    Mat C_, B_, y_;
    std::vector<double> penalty_;
    std::size_t window_ = 0;
    std::uint64_t generation_ = 0, evaluations_ = 0;
    std::vector<double> history_;
    double best_f_ = HUGE_VAL;
    std::vector<double> best_x_;
    bool done_ = false;
};

// Runs the given CMA-ES runs side by side, one batch per generation (all runs' points), until
// each is done or has spent `share` evaluations, or the phase ends. Returns false when the
// session or the phase stopped it.
bool advance(std::vector<CmaRun*>& runs, std::uint64_t share, const std::vector<View>& views,
             Normal& normal, Spender& spender, std::uint64_t phase_end,
             std::vector<Point>& archive) {
    const std::size_t d = views[0].lo.size();
    std::vector<std::uint64_t> start_evals;
    for (auto* r : runs) start_evals.push_back(r->evaluations());
    for (;;) {
        std::vector<CmaRun*> active;
        std::vector<double> x;
        for (std::size_t i = 0; i < runs.size(); ++i)
            if (!runs[i]->done() && runs[i]->evaluations() - start_evals[i] < share) {
                active.push_back(runs[i]);
                runs[i]->ask(views[runs[i]->view()], normal, x);
            }
        if (active.empty()) return true;
        if (spender.session().should_stop() || spender.left(phase_end) == 0) return false;
        std::vector<double> f(x.size() / d);
        const std::size_t done = spender.evaluate(x, f, f.size(), phase_end);
        for (std::size_t i = 0; i < done; ++i)
            archive.push_back(
                {std::vector<double>(x.begin() + static_cast<std::ptrdiff_t>(i * d),
                                     x.begin() + static_cast<std::ptrdiff_t>((i + 1) * d)),
                 f[i]});
        std::size_t offset = 0;
        for (auto* r : active) {
            const std::size_t mine = std::min(r->lambda(), done > offset ? done - offset : 0);
            r->tell(x.data() + offset * d, f.data() + offset, mine);
            offset += r->lambda();
        }
        if (done < f.size()) return false;
    }
}

// Latin hypercube in the unit cube: each gain's range cut into n strata, one point per stratum.
std::vector<double> latin_hypercube(std::size_t n, std::size_t d, Rng& rng) {
    std::vector<double> u(n * d);
    std::vector<std::size_t> perm(n);
    for (std::size_t j = 0; j < d; ++j) {
        std::iota(perm.begin(), perm.end(), std::size_t{0});
        for (std::size_t i = n; i > 1; --i) {  // Fisher-Yates
            const auto k = static_cast<std::size_t>(rng.uniform() * static_cast<double>(i));
            std::swap(perm[i - 1], perm[std::min(k, i - 1)]);
        }
        for (std::size_t i = 0; i < n; ++i)
            u[i * d + j] = (static_cast<double>(perm[i]) + rng.uniform()) / static_cast<double>(n);
    }
    return u;
}

}  // namespace

AutoOptimizer::AutoOptimizer(AutoOptions options) : options_(options) {
    if (!(options_.screen_fraction >= 0 && options_.screen_fraction < 1) ||
        !(options_.polish_fraction >= 0 && options_.polish_fraction < 1) ||
        !(options_.screen_fraction + options_.polish_fraction < 1) ||
        !(options_.sample_fraction >= 0 && options_.sample_fraction <= options_.polish_fraction) ||
        !(options_.screen_face_share >= 0 && options_.screen_face_share <= 1) ||
        !(options_.screen_linear_share >= 0 && options_.screen_linear_share <= 1))
        throw AlgorithmError(
            "auto: screening and polish shares must be in [0, 1) and sum below 1, the sampling "
            "share at most the polish share, the face and linear shares in [0, 1]");
    if (!(options_.sample_min_step > 0 && options_.sample_min_step <= options_.sample_max_step))
        throw AlgorithmError("auto: sampling steps must satisfy 0 < min <= max");
    if (!(options_.log_floor > 0 && options_.log_floor < 1))
        throw AlgorithmError("auto: log_floor must be in (0, 1)");
    if (options_.min_population < 4) throw AlgorithmError("auto: population must be at least 4");
}

void AutoOptimizer::run(Session& session) const {
    const Problem& problem = session.problem();
    const std::size_t d = session.dimension();
    const AutoOptions& o = options_;
    Spender spender(session);
    const std::uint64_t budget = spender.left(spender.end());
    if (budget == 0 || session.should_stop()) return;
    Rng rng(session.seed() ^ 0xA0761D6478BD642FULL);

    std::vector<View> views;
    views.emplace_back(problem, true, o.log_span, o.log_floor);
    if (o.restart_views && views[0].any_log())
        views.emplace_back(problem, false, o.log_span, o.log_floor);
    std::vector<Point> archive;
    archive.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(budget, 1u << 20)));

    // 1. Screening: a Latin hypercube, a share of it on the faces, a share through the linear
    // view (and the start point, if one was given).
    const std::uint64_t screen_end =
        session.evaluations() +
        std::min<std::uint64_t>(
            budget, std::max<std::uint64_t>(4 * (d + 1),
                                            static_cast<std::uint64_t>(std::floor(
                                                o.screen_fraction * static_cast<double>(budget)))));
    {
        const auto total = static_cast<std::size_t>(screen_end - session.evaluations());
        std::vector<double> x;
        if (session.x0()) {
            for (std::size_t j = 0; j < d; ++j)
                x.push_back(std::clamp((*session.x0())[j], problem.lower[j], problem.upper[j]));
        }
        {
            const std::size_t m = total - x.size() / d;
            auto u = latin_hypercube(m, d, rng);
            // A share of the points is moved onto a face of the box: one random gain to its
            // lower or upper bound (a tuned gain often ends as large or small as allowed).
            for (std::size_t i = 0; i < m; ++i)
                if (rng.uniform() < o.screen_face_share) {
                    const auto j = std::min(
                        d - 1, static_cast<std::size_t>(rng.uniform() * static_cast<double>(d)));
                    u[i * d + j] = rng.uniform() < 0.5 ? 0.0 : 1.0;
                }
            // With a linear view, the first screen_linear_share of the points (a random subset:
            // the hypercube's strata are permuted) are mapped through it, so that the screening
            // also sees the top of the log-scaled gains' ranges.
            const auto m_linear =
                views.size() > 1 ? static_cast<std::size_t>(
                                       std::floor(o.screen_linear_share * static_cast<double>(m)))
                                 : std::size_t{0};
            for (std::size_t i = 0; i < m; ++i)
                for (std::size_t j = 0; j < d; ++j)
                    x.push_back(views[i < m_linear ? 1 : 0].to_x(j, u[i * d + j]));
        }
        // In chunks, so that the time limit and the cancel flag are seen during the screening.
        const std::size_t chunk = 64;
        std::vector<double> cx(chunk * d), cf(chunk);
        for (std::size_t b = 0; b * chunk * d < x.size(); ++b) {
            const std::size_t m = std::min(chunk, x.size() / d - b * chunk);
            std::copy_n(x.begin() + static_cast<std::ptrdiff_t>(b * chunk * d), m * d, cx.begin());
            const std::size_t done = spender.evaluate(cx, cf, m, screen_end);
            for (std::size_t i = 0; i < done; ++i)
                archive.push_back(
                    {std::vector<double>(cx.begin() + static_cast<std::ptrdiff_t>(i * d),
                                         cx.begin() + static_cast<std::ptrdiff_t>((i + 1) * d)),
                     cf[i]});
            if (done < m) break;
        }
    }

    // 2. Tournaments: K CMA-ES runs side by side (started at the best distinct points seen so
    // far), halved by their best value after each round (successive halving), until one is
    // left, which runs until it ends. A tournament that ends early is followed by another with
    // twice the population, from points away from where the earlier runs ended, in the next
    // view (the views taken in turn: a restart in the linear view hedges against the log view's
    // bias towards small gains).
    const std::size_t lambda0 = std::max<std::size_t>(
        o.min_population,
        4 + static_cast<std::size_t>(std::floor(3.0 * std::log(static_cast<double>(d)))));
    const std::uint64_t race_end =
        spender.end() -
        std::min<std::uint64_t>(spender.left(spender.end()),
                                static_cast<std::uint64_t>(
                                    std::floor(o.polish_fraction * static_cast<double>(budget))));
    Normal normal(rng);
    std::vector<std::pair<std::size_t, std::vector<double>>> ended;  // (view, final mean)
    Point best{{}, HUGE_VAL};
    std::size_t best_view = 0;
    for (const auto& p : archive)
        if (p.f < best.f) best = p;
    auto distinct_starts = [&](std::size_t count, std::size_t v) {
        // The best archived points, each farther than 0.1 (max-norm, in view v's cube) from the
        // starts already chosen and from where earlier runs (in any view) ended. Uniform points
        // when the archive runs out.
        std::vector<std::size_t> idx(archive.size());
        std::iota(idx.begin(), idx.end(), std::size_t{0});
        std::stable_sort(idx.begin(), idx.end(),
                         [&](std::size_t a, std::size_t b) { return archive[a].f < archive[b].f; });
        std::vector<std::pair<std::size_t, std::vector<double>>> chosen;
        std::size_t c = 0;
        for (std::size_t k = 0; k < count; ++k) {
            std::vector<double> u(d);
            bool found = false;
            for (; c < idx.size() && !found; ++c) {
                for (std::size_t j = 0; j < d; ++j) u[j] = views[v].to_u(j, archive[idx[c]].x[j]);
                found = true;
                auto near = [&](const std::pair<std::size_t, std::vector<double>>& e) {
                    double dist = 0;
                    for (std::size_t j = 0; j < d; ++j) {
                        const double ej =
                            e.first == v ? e.second[j]
                                         : views[v].to_u(j, views[e.first].to_x(j, e.second[j]));
                        dist = std::max(dist, std::abs(u[j] - ej));
                    }
                    return dist < 0.1;
                };
                if (std::any_of(chosen.begin(), chosen.end(), near) ||
                    std::any_of(ended.begin(), ended.end(), near))
                    found = false;
            }
            if (!found)
                for (std::size_t j = 0; j < d; ++j) u[j] = rng.uniform();
            chosen.emplace_back(v, u);
        }
        return chosen;
    };
    for (std::size_t t = 0; spender.left(race_end) > 0 && !session.should_stop(); ++t) {
        const std::uint64_t left = spender.left(race_end);
        const auto lambda = static_cast<std::size_t>(std::round(
            static_cast<double>(lambda0) * std::pow(o.population_growth, static_cast<double>(t))));
        // As many runs as give each at least 10 generations in the first round.
        std::size_t k = o.runs;
        const auto rounds_of = [](std::size_t m) {
            std::size_t r = 1;
            while ((std::size_t{1} << (r - 1)) < m) ++r;
            return r;
        };
        while (k > 1 && left / rounds_of(k) / k < 10 * lambda) k /= 2;
        std::vector<CmaRun> runs;
        for (const auto& [v, u] : distinct_starts(k, t % views.size()))
            runs.emplace_back(v, u, o.initial_step, lambda, o);
        std::vector<CmaRun*> alive;
        for (auto& r : runs) alive.push_back(&r);
        const std::size_t rounds = rounds_of(k);
        bool stopped = false;
        for (std::size_t round = 0; round < rounds && !stopped; ++round) {
            const std::uint64_t share = round + 1 == rounds
                                            ? std::numeric_limits<std::uint64_t>::max()
                                            : left / rounds / alive.size();
            stopped = !advance(alive, share, views, normal, spender, race_end, archive);
            std::stable_sort(alive.begin(), alive.end(), [](const CmaRun* a, const CmaRun* b) {
                return a->best() < b->best();
            });
            if (round + 1 < rounds) alive.resize(std::max<std::size_t>(1, alive.size() / 2));
        }
        std::uint64_t spent = 0;
        for (auto& r : runs) {
            spent += r.evaluations();
            ended.emplace_back(r.view(), r.mean());
            if (r.best() < best.f) {
                best = {r.best_x(), r.best()};
                best_view = r.view();
            }
        }
        if (stopped || spent == 0) break;
    }

    // 3. Polish: CMA-ES runs from the best point in the view that found it, the step halved at
    // each restart, until only the final sampling's share is left.
    const std::uint64_t sample_end =
        spender.end() -
        std::min<std::uint64_t>(spender.left(spender.end()),
                                static_cast<std::uint64_t>(
                                    std::floor(o.sample_fraction * static_cast<double>(budget))));
    double step = o.polish_step;
    while (spender.left(sample_end) > 0 && !session.should_stop() && !best.x.empty()) {
        std::vector<double> start(d);
        for (std::size_t j = 0; j < d; ++j) start[j] = views[best_view].to_u(j, best.x[j]);
        CmaRun run(best_view, start, step, std::max(o.polish_population, lambda0), o);
        std::vector<CmaRun*> one = {&run};
        const bool ok = advance(one, std::numeric_limits<std::uint64_t>::max(), views, normal,
                                spender, sample_end, archive);
        if (run.best() < best.f) best = {run.best_x(), run.best()};
        if (!ok || run.evaluations() == 0) break;
        step = std::max(step / 2, 1e-6);
    }

    // 4. Final sampling around the best point. The cost of a sampled switching controller can be
    // rugged at every scale (its chattering depends on the exact switching sequence), with the
    // best values in narrow dips: the rest of the budget samples the neighbourhood at every
    // scale at once and keeps the best point found.
    if (best.x.empty()) return;
    const View& view = views[best_view];
    std::vector<double> centre(d);
    for (std::size_t j = 0; j < d; ++j) centre[j] = view.to_u(j, best.x[j]);
    const double log_min = std::log(o.sample_min_step), log_max = std::log(o.sample_max_step);
    const std::size_t batch = std::max<std::size_t>(1, o.sample_batch);
    std::vector<double> x(batch * d), u(batch * d), f(batch);
    while (spender.left(spender.end()) > 0 && !session.should_stop()) {
        for (std::size_t k = 0; k < batch; ++k) {
            const double s = std::exp(log_min + (log_max - log_min) * rng.uniform());
            std::copy(centre.begin(), centre.end(), u.begin() + static_cast<std::ptrdiff_t>(k * d));
            if (rng.uniform() < o.sample_one_gain) {
                const auto j = std::min(
                    d - 1, static_cast<std::size_t>(rng.uniform() * static_cast<double>(d)));
                u[k * d + j] += s * normal();
            } else {
                for (std::size_t j = 0; j < d; ++j) u[k * d + j] += s * normal();
            }
            for (std::size_t j = 0; j < d; ++j) {
                u[k * d + j] = std::clamp(u[k * d + j], 0.0, 1.0);
                x[k * d + j] = view.to_x(j, u[k * d + j]);
            }
        }
        const std::size_t done = spender.evaluate(x, f, batch, spender.end());
        for (std::size_t i = 0; i < done; ++i)
            if (f[i] < best.f) {
                best = {std::vector<double>(x.begin() + static_cast<std::ptrdiff_t>(i * d),
                                            x.begin() + static_cast<std::ptrdiff_t>((i + 1) * d)),
                        f[i]};
                std::copy_n(u.begin() + static_cast<std::ptrdiff_t>(i * d), d, centre.begin());
            }
        if (done < batch) break;
    }
}

}  // namespace opt
