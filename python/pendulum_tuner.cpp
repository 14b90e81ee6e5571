// The Python module pendulum_tuner (README "Python"): scenarios, one rollout, the batched cost
// engine and a tuning run, on the library the programs use. Every bad input is a ValueError (a
// bad array's type a TypeError) carrying the programs' message, which names the field.
#include <dlfcn.h>
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"
#include "apps/tuning/tuning.hpp"
#include "core/cost_engine.hpp"
#include "core/errors.hpp"
#include "core/scenario.hpp"
#include "core/simulator.hpp"
#include "optimizers/optimizer.hpp"

namespace py = pybind11;
using namespace pendulum;

namespace {

// A JSON value (the programs' own objects) as Python objects: through the text, so every double
// comes back with the same bits (nlohmann prints the shortest round-trip form).
py::object to_python(const nlohmann::ordered_json& j) {
    return py::module_::import("json").attr("loads")(j.dump());
}

// The shipped scenarios' folder: the source tree's data/ for a module in its build folder, else
// PREFIX/share/pendulum-tuner/scenarios for one installed in PREFIX/lib/pendulum-tuner/python.
std::string scenarios_dir() {
    namespace fs = std::filesystem;
    Dl_info info{};
    if (dladdr(reinterpret_cast<void*>(&scenarios_dir), &info) != 0 && info.dli_fname) {
        std::error_code ec;
        const fs::path here = fs::canonical(info.dli_fname, ec).parent_path();
        std::error_code ec2;
        if (!ec && fs::equivalent(here, TUNER_MODULE_BUILD_DIR, ec2))
            return std::string(TUNER_SOURCE_DIR) + "/data/scenarios";
        if (!ec) return (here / "../../../share/pendulum-tuner/scenarios").lexically_normal();
    }
    return std::string(TUNER_SOURCE_DIR) + "/data/scenarios";
}

// A shipped scenario's name (no '/', no .json ending) or a file, as the programs' --scenario.
Scenario load_named(const std::string& name_or_path) {
    if (name_or_path.empty()) throw InputError("", "scenario", "empty path");
    if (!app::is_shipped_name(name_or_path)) return load_scenario(name_or_path);
    const std::string dir = scenarios_dir();
    const std::string file = dir + "/" + name_or_path + ".json";
    std::error_code ec;
    if (std::filesystem::is_regular_file(file, ec)) return load_scenario(file);
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
        if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    throw InputError("", "",
                     fmt::format("'{}' is not a shipped scenario ({}); a file needs a path with a "
                                 "'/' or a .json ending",
                                 name_or_path, fmt::join(names, ", ")));
}

// A scenario from a dict, in the dict's key order, through the files' own parser and checks.
Scenario from_dict(const py::dict& d, const std::string& source) {
    const std::string text = py::module_::import("json")
                                 .attr("dumps")(d, py::arg("allow_nan") = true)
                                 .cast<std::string>();
    return parse_scenario(text, source);
}

// What a `scenario` argument may be: a Scenario, a name or path, or a dict.
Scenario as_scenario(const py::object& s) {
    if (py::isinstance<Scenario>(s)) return s.cast<Scenario>();
    if (py::isinstance<py::str>(s)) return load_named(s.cast<std::string>());
    if (py::isinstance<py::dict>(s)) return from_dict(s.cast<py::dict>(), "<dict>");
    throw py::type_error("scenario: a Scenario, a shipped scenario's name, a path or a dict");
}

std::vector<double> as_gains(ControllerKind kind, const py::object& gains) {
    std::vector<double> g;
    try {
        g = gains.cast<std::vector<double>>();
    } catch (const py::cast_error&) {
        throw py::type_error("gains: a sequence of numbers");
    }
    validate_gains(kind, g, "", "gains");
    return g;
}

// X: an (n, d) C-contiguous float64 NumPy array of finite gains, d = the controller's gains.
const double* check_batch(const py::object& obj, std::size_t d, std::size_t& n) {
    if (!py::isinstance<py::array>(obj))
        throw py::type_error(
            fmt::format("X: a NumPy array of shape (n, {}) expected, got {}; use numpy.asarray(X, "
                        "dtype=numpy.float64)",
                        d, py::str(py::type::of(obj).attr("__name__")).cast<std::string>()));
    const auto a = obj.cast<py::array>();
    if (!a.dtype().is(py::dtype::of<double>()))
        throw py::type_error(
            fmt::format("X: dtype float64 expected, got {}; use X.astype(numpy.float64)",
                        py::str(a.dtype()).cast<std::string>()));
    if (a.ndim() != 2 || static_cast<std::size_t>(a.shape(1)) != d)
        throw py::value_error(
            fmt::format("X: shape (n, {}) expected (one row per gain vector), got {}", d,
                        py::str(py::handle(obj).attr("shape")).cast<std::string>()));
    if ((a.flags() & py::array::c_style) == 0)
        throw py::value_error(
            "X: a C-contiguous array expected (a transposed or sliced view is not); use "
            "numpy.ascontiguousarray(X)");
    n = static_cast<std::size_t>(a.shape(0));
    const double* x = static_cast<const double*>(a.data());
    for (std::size_t i = 0; i < n * d; ++i)
        if (!std::isfinite(x[i]))
            throw py::value_error(
                fmt::format("X[{}, {}]: gains must be finite, got {}", i / d, i % d, x[i]));
    return x;
}

py::dict trajectory_arrays(const Scenario& scenario, ControllerKind kind,
                           const std::vector<double>& gains) {
    std::vector<TrajectorySample> samples;
    {
        py::gil_scoped_release release;
        rollout(scenario, kind, gains, scenario.plant, &samples);
    }
    const std::vector<std::string> columns = trajectory_columns(kind, scenario);
    std::vector<py::array_t<double>> arrays;
    for (std::size_t c = 0; c < columns.size(); ++c)
        arrays.emplace_back(static_cast<py::ssize_t>(samples.size()));
    for (std::size_t k = 0; k < samples.size(); ++k) {
        const std::vector<double> v = trajectory_values(samples[k], kind, scenario);
        for (std::size_t c = 0; c < columns.size(); ++c) arrays[c].mutable_data()[k] = v[c];
    }
    py::dict out;
    for (std::size_t c = 0; c < columns.size(); ++c) out[py::str(columns[c])] = arrays[c];
    return out;
}

py::dict simulate(const std::string& controller, const py::object& gains_obj,
                  const py::object& scenario_obj, bool trajectory) {
    const ControllerKind kind = parse_controller(controller, "", "controller");
    const std::vector<double> gains = as_gains(kind, gains_obj);
    const Scenario scenario = as_scenario(scenario_obj);
    ScenarioEvaluation ev;
    {
        py::gil_scoped_release release;
        ev = evaluate_scenario(scenario, kind, gains);
    }
    // The object `simulate --json` prints (docs/cli.md §2).
    nlohmann::ordered_json j;
    j["controller"] = controller;
    j["gains"] = gains;
    j["scenario"] = scenario.name;
    j["cost"] = app::optional_number(ev.cost);
    j["diverged"] = ev.diverged;
    j["metrics"] = ev.metrics ? app::metrics_json(*ev.metrics) : nlohmann::ordered_json(nullptr);
    py::dict out = to_python(j).cast<py::dict>();
    if (trajectory) out["trajectory"] = trajectory_arrays(scenario, kind, gains);
    return out;
}

// The cost engine for Python: evaluate(X) with the GIL released, on all its threads.
class PyCostEngine {
  public:
    PyCostEngine(const std::string& controller, const py::object& scenario, int threads)
        : engine_(as_scenario(scenario), parse_controller(controller, "", "controller"),
                  check_threads(threads)) {}

    py::array_t<double> evaluate(const py::object& X, bool nan_for_divergence) {
        std::size_t n = 0;
        const double* x = check_batch(X, engine_.dimension(), n);
        py::array_t<double> costs(static_cast<py::ssize_t>(n));
        double* f = costs.mutable_data();
        const std::span<const double> in(x, n * engine_.dimension());
        {
            py::gil_scoped_release release;
            if (!nan_for_divergence) {
                engine_.evaluate(in, std::span<double>(f, n));
            } else {
                const auto raw = engine_.evaluate_raw(in, n);
                for (std::size_t i = 0; i < n; ++i)
                    f[i] = raw[i] && std::isfinite(*raw[i]) ? *raw[i] : std::nan("");
            }
        }
        return costs;
    }
    std::size_t dimension() const { return engine_.dimension(); }
    int threads() const { return engine_.threads(); }
    std::uint64_t evaluations() const { return engine_.evaluations(); }
    std::string controller() const { return std::string(controller_name(engine_.controller())); }

  private:
    static int check_threads(int threads) {
        if (threads < 0 || threads > app::kMaxThreads)
            throw app::FieldError("threads", fmt::format("must be 0 (all cores) to {}, got {}",
                                                         app::kMaxThreads, threads));
        return threads;
    }
    CostEngine engine_;
};

template <class T>
std::optional<T> optional_arg(const py::object& o) {
    if (o.is_none()) return std::nullopt;
    return o.cast<T>();
}

py::dict tune(const std::string& controller, const py::object& scenario_obj,
              const std::string& algo, std::int64_t seed, const py::object& max_evals, int threads,
              const py::object& swarm, const py::object& iterations, const py::object& time_limit,
              const py::object& target, const py::object& bounds) {
    app::TuneFields fields;
    fields.algo = algo;
    fields.controller = controller;
    if (py::isinstance<py::str>(scenario_obj)) {
        fields.scenario_path = scenario_obj.cast<std::string>();
        fields.scenario = load_named(fields.scenario_path);
    } else {
        fields.scenario = as_scenario(scenario_obj);
        fields.scenario_path = fields.scenario->source;
    }
    fields.seed = seed;
    fields.threads = threads;
    fields.max_evals = optional_arg<std::int64_t>(max_evals);
    fields.swarm = optional_arg<std::int64_t>(swarm);
    fields.iterations = optional_arg<std::int64_t>(iterations);
    fields.time_limit = optional_arg<double>(time_limit);
    fields.target = optional_arg<double>(target);
    app::TuneRequest req = app::build_tune_request(fields);
    if (!bounds.is_none()) {
        const auto text = py::module_::import("json").attr("dumps")(bounds).cast<std::string>();
        app::apply_bounds_json(nlohmann::ordered_json::parse(text), "", "bounds", req.controller,
                               req.lower, req.upper);
    }
    app::probe_algorithm(req);

    // Ctrl-C: the run stops at its next iteration and returns its best so far (stop_reason
    // "cancelled"), as the programs do.
    std::atomic<bool> cancel{false};
    const opt::Observer observer = [&cancel](const opt::HistoryRow&) {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {
            PyErr_Clear();
            cancel.store(true);
        }
    };
    app::TuneOutcome out;
    {
        py::gil_scoped_release release;
        out = app::run_tuning(req, observer, &cancel);
    }
    py::dict result = to_python(app::tune_result_json(req, out, std::nullopt)).cast<py::dict>();
    const auto& h = out.result.history;
    const std::size_t d = out.result.names.size();
    py::array_t<std::uint64_t> iteration(static_cast<py::ssize_t>(h.size()));
    py::array_t<std::uint64_t> evaluations(static_cast<py::ssize_t>(h.size()));
    py::array_t<double> wall(static_cast<py::ssize_t>(h.size()));
    py::array_t<double> best_cost(static_cast<py::ssize_t>(h.size()));
    py::array_t<double> best_x({static_cast<py::ssize_t>(h.size()), static_cast<py::ssize_t>(d)});
    for (std::size_t i = 0; i < h.size(); ++i) {
        iteration.mutable_data()[i] = h[i].iteration;
        evaluations.mutable_data()[i] = h[i].evaluations;
        wall.mutable_data()[i] = h[i].wall_time_s;
        best_cost.mutable_data()[i] = h[i].best_cost;
        for (std::size_t k = 0; k < d; ++k)
            best_x.mutable_data()[i * d + k] = k < h[i].best_x.size() ? h[i].best_x[k] : NAN;
    }
    py::dict history;
    history["iteration"] = iteration;
    history["evaluations"] = evaluations;
    history["wall_time_s"] = wall;
    history["best_cost"] = best_cost;
    history["best_x"] = best_x;
    result["history"] = history;
    return result;
}

}  // namespace

PYBIND11_MODULE(pendulum_tuner, m) {
    m.doc() =
        "pendulum-tuner's library from Python: scenarios, rollouts, the batched cost engine and "
        "tuning runs (README 'Python').";

    // The programs' input errors, with their messages, as ValueError.
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const InputError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const app::FieldError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const app::UsageError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const std::invalid_argument& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        }
    });

    py::class_<Scenario>(m, "Scenario", "A validated scenario (docs/scenarios.md).")
        .def_readonly("name", &Scenario::name)
        .def_readonly("description", &Scenario::description)
        .def_readonly("source", &Scenario::source)
        .def_readonly("horizon", &Scenario::horizon)
        .def_readonly("dt", &Scenario::dt)
        .def_readonly("steps", &Scenario::steps)
        .def_readonly("u_max", &Scenario::u_max)
        .def_property_readonly("mode",
                               [](const Scenario& s) { return std::string(mode_name(s.mode)); })
        .def("__repr__", [](const Scenario& s) {
            return fmt::format("<Scenario {} ({}, dt {}, horizon {})>", s.name, mode_name(s.mode),
                               s.dt, s.horizon);
        });

    m.def(
        "load_scenario", [](const py::object& s) { return as_scenario(s); },
        py::arg("path_or_name"),
        "A shipped scenario by name ('paper-nominal'), a scenario file by path, or a dict with "
        "a file's keys; ValueError naming the field when it is invalid.");
    m.def("scenario_from_dict", &from_dict, py::arg("scenario"), py::arg("source") = "<dict>",
          "A scenario from a dict, checked like a file (keys in the dict's order); `source` "
          "names it in messages.");
    m.def("simulate", &simulate, py::arg("controller"), py::arg("gains"), py::arg("scenario"),
          py::arg("trajectory") = false,
          "One closed-loop rollout: the dict `simulate --json` prints; with trajectory=True "
          "also 'trajectory', a dict of NumPy arrays (simulate --trajectory's columns).");
    py::class_<PyCostEngine>(m, "CostEngine",
                             "The batched cost engine on all cores (threads=0) or `threads`.")
        .def(py::init<const std::string&, const py::object&, int>(), py::arg("controller"),
             py::arg("scenario"), py::arg("threads") = 0)
        .def("evaluate", &PyCostEngine::evaluate, py::arg("X"),
             py::arg("nan_for_divergence") = false,
             "Costs of the rows of X, an (n, d) C-contiguous float64 array of finite gains. A "
             "diverged evaluation costs 1e9 (the optimisers' penalty), or NaN with "
             "nan_for_divergence=True. Releases the GIL.")
        .def_property_readonly("dimension", &PyCostEngine::dimension)
        .def_property_readonly("threads", &PyCostEngine::threads)
        .def_property_readonly("evaluations", &PyCostEngine::evaluations)
        .def_property_readonly("controller", &PyCostEngine::controller);
    m.attr("DIVERGENCE_PENALTY") = CostEngine::kDivergencePenalty;
    m.def("tune", &tune, py::arg("controller"), py::arg("scenario") = "paper-nominal",
          py::arg("algo") = "pso", py::arg("seed") = 1, py::arg("max_evals") = py::none(),
          py::arg("threads") = 0, py::arg("swarm") = py::none(), py::arg("iterations") = py::none(),
          py::arg("time_limit") = py::none(), py::arg("target") = py::none(),
          py::arg("bounds") = py::none(),
          "One tuning run: the dict `tuner --json` prints, with 'history' as NumPy arrays. "
          "bounds: {'c': (1, 10), ...}. Ctrl-C stops it with its best so far.");
    m.def("list_algorithms", [] {
        py::list out;
        for (const auto& a : opt::list_algorithms()) {
            py::dict d;
            d["name"] = a.name;
            d["summary"] = a.summary;
            out.append(d);
        }
        return out;
    });
    m.def("list_controllers", [] { return to_python(app::controllers_json()); });
}
