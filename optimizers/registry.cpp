#include <fmt/format.h>

#include "optimizers/auto_optimizer.hpp"
#include "optimizers/multistage.hpp"
#include "optimizers/nlopt_optimizer.hpp"
#include "optimizers/optimizer.hpp"
#include "optimizers/pagmo_optimizer.hpp"
#include "optimizers/pso.hpp"

namespace opt {

namespace {
std::unique_ptr<Optimizer> make_single(const std::string& name, const AlgorithmSettings& settings) {
    if (name == "pso" || name.rfind("pso:", 0) == 0) {
        PsoOptions o = PsoOptions::preset_named(name == "pso" ? "paper" : name.substr(4));
        if (settings.swarm) o.swarm = *settings.swarm;
        if (settings.iterations) o.iterations = *settings.iterations;
        if (o.swarm == 0) throw AlgorithmError("--swarm must be at least 1");
        if (o.iterations && *o.iterations == 0)
            throw AlgorithmError("--iterations must be at least 1");
        return std::make_unique<Pso>(o);
    }
    if (name.rfind("nlopt:", 0) == 0) {
        NloptOptions o;
        std::string spec = name.substr(6);
        if (const auto plus = spec.find('+'); plus != std::string::npos) {
            o.local_algorithm = spec.substr(plus + 1);
            spec = spec.substr(0, plus);
            if (spec.find("MLSL") == std::string::npos)
                throw AlgorithmError(fmt::format(
                    "'{}': only GN_MLSL and GN_MLSL_LDS take a local method after '+'", name));
        }
        o.algorithm = spec;
        return std::make_unique<NloptOptimizer>(o);
    }
    if (name == "auto") return std::make_unique<AutoOptimizer>();
    if (name.rfind("pagmo:", 0) == 0) {
        PagmoOptions o;
        o.algorithm = name.substr(6);
        o.population = settings.swarm;
        if (o.population && *o.population == 0) throw AlgorithmError("--swarm must be at least 1");
        return std::make_unique<PagmoOptimizer>(o);
    }
    throw AlgorithmError(
        fmt::format("unknown algorithm '{}' (tuner --list-algos lists them)", name));
}
}  // namespace

std::unique_ptr<Optimizer> make_optimizer(const std::string& name,
                                          const AlgorithmSettings& settings) {
    if (const auto gt = name.find('>'); gt != std::string::npos) {
        const std::string a = name.substr(0, gt), b = name.substr(gt + 1);
        if (a.empty() || b.empty() || b.find('>') != std::string::npos)
            throw AlgorithmError(fmt::format("'{}': a two-stage name is FIRST>SECOND", name));
        return std::make_unique<TwoStage>(make_single(a, settings), make_single(b, settings));
    }
    return make_single(name, settings);
}

std::vector<AlgorithmInfo> list_algorithms() {
    std::vector<AlgorithmInfo> out = {
        {"auto",
         "the project's own: screening, restarted CMA-ES (growing population) in linear and log "
         "views of the box, then a polish (README: the auto method)"},
        {"pso", "same as pso:paper"},
        {"pso:paper",
         "PSO as the paper's Table 1: 30 particles, 100 iterations, C1 = C2 = 2, w = 1.4 (velocity "
         "clamp 0.2 of the box)"},
        {"pso:clerc", "PSO with Clerc's constriction-equivalent w = 0.7298, C1 = C2 = 1.49618"},
        {"pso:linear", "PSO with w falling linearly from 0.9 to 0.4, C1 = C2 = 2"},
    };
    for (auto& a : nlopt_algorithms()) {
        if (a.name.find("MLSL") != std::string::npos)
            a.summary += " (local method LN_BOBYQA; choose one with +LN_NAME)";
        out.push_back(a);
    }
    for (auto& a : pagmo_algorithms()) out.push_back(a);
    out.push_back({"A>B",
                   "two stages: A spends 80% of the evaluations, B polishes A's best point (e.g. "
                   "pso:clerc>nlopt:LN_BOBYQA)"});
    return out;
}

}  // namespace opt
