#include "apps/reproduce/reproduce.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "apps/common/app_common.hpp"
#include "apps/plot/gnuplot.hpp"
#include "apps/reproduce/reproduce_parts.hpp"
#include "apps/suite/suite.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"
#include "optimizers/history.hpp"
#include "optimizers/stats.hpp"

namespace pendulum::app {

namespace fs = std::filesystem;

namespace {

std::size_t paper_index(ControllerKind c) {
    const auto& k = paper_controllers();
    return static_cast<std::size_t>(std::find(k.begin(), k.end(), c) - k.begin());
}

// 1-based gnuplot column of `name` in a trajectory file of `c` (core/simulator.hpp).
std::size_t trajectory_column(ControllerKind c, const Scenario& scenario, const std::string& name) {
    const auto cols = trajectory_columns(c, scenario);
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin()) + 1;
}
const char* const kScenarios[] = {"paper-nominal", "paper-load"};

nlohmann::ordered_json trajectory_json(ControllerKind c, const Scenario& scenario,
                                       const std::vector<TrajectorySample>& samples) {
    nlohmann::ordered_json j;
    const auto columns = trajectory_columns(c, scenario);
    for (const auto& name : columns) j[name] = nlohmann::ordered_json::array();
    for (const auto& p : samples) {
        const auto values = trajectory_values(p, c, scenario);
        for (std::size_t i = 0; i < columns.size(); ++i) j[columns[i]].push_back(values[i]);
    }
    return j;
}

std::string fmt_opt(std::optional<double> x, const char* spec = "{:.4g}") {
    return x ? fmt::format(fmt::runtime(spec), *x) : std::string("–");
}

std::string gains_text(const std::vector<double>& g) {
    std::vector<std::string> parts;
    for (double x : g) parts.push_back(fmt::format("{:.5g}", x));
    return fmt::format("[{}]", fmt::join(parts, ", "));
}

struct Row {
    std::string label;
    std::vector<double> gains;
    ScenarioEvaluation ev;
};

std::string traj_name(const std::string& scenario, ControllerKind c, const char* which) {
    return fmt::format("traj_{}_{}_{}", file_name_part(scenario), controller_name(c), which);
}

Figure response_figure(const std::string& out_dir, const std::string& file,
                       const std::string& scenario, const std::vector<ControllerKind>& cs,
                       const std::string& caption) {
    std::string th = "plot ", om = "plot ";
    const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c"};
    bool first = true;
    for (std::size_t i = 0; i < cs.size(); ++i) {
        const std::string c(controller_name(cs[i]));
        for (const char* which : {"paper", "found"}) {
            const std::string f = "data/" + traj_name(scenario, cs[i], which) + ".csv";
            if (!fs::exists(out_dir + "/" + f)) continue;
            const std::string style =
                fmt::format("with lines lw 2 lc rgb '{}' dt {} title '{} ({} gains)'", colours[i],
                            std::string(which) == "paper" ? 1 : 2, c, which);
            th += fmt::format("{}'{}' skip 1 using 1:($2*180/pi) {}", first ? "" : ", \\\n     ", f,
                              style);
            om += fmt::format("{}'{}' skip 1 using 1:3 {}", first ? "" : ", \\\n     ", f, style);
            first = false;
        }
    }
    th += fmt::format(
        ", \\\n     'data/{}.csv' skip 1 using 1:($4*180/pi) with lines lw 1 lc rgb 'black' dt "
        "3 title 'reference'",
        traj_name(scenario, cs[0], "paper"));
    const std::string body = fmt::format(
        "set multiplot layout 2,1 title '{}' noenhanced\nset xlabel 'time (s)'\nset ylabel "
        "'angle θ (deg)'\n{}\n"
        "set ylabel 'angular velocity dθ/dt (rad/s)'\n{}\nunset multiplot",
        caption, th, om);
    render_plot(out_dir, file, body, 900, 800);
    return {file, caption};
}

Figure control_figure(const std::string& out_dir, const std::string& file,
                      const std::string& scenario, ControllerKind c, const std::string& caption) {
    std::string body = fmt::format(
        "set title '{}' noenhanced\nset xlabel 'time (s)'\nset ylabel 'control u (V)'\nplot ",
        caption);
    body += fmt::format(
        "'data/{}.csv' skip 1 using 1:6 with lines lw 1 lc rgb '#1f77b4' title 'paper gains'",
        traj_name(scenario, c, "paper"));
    if (fs::exists(out_dir + "/data/" + traj_name(scenario, c, "found") + ".csv"))
        body += fmt::format(
            ", \\\n     'data/{}.csv' skip 1 using 1:6 with lines lw 1 lc rgb '#d62728' title "
            "'found gains'",
            traj_name(scenario, c, "found"));
    render_plot(out_dir, file, body);
    return {file, caption};
}

Figure phihat_figure(const std::string& out_dir, const Suite& suite) {
    std::string body =
        "set title 'Fig 12: disturbance estimate of ASTSMC against the true load, Scenario II' "
        "noenhanced\n"
        "set xlabel 'time (s)'\nset ylabel 'torque (N m)'\nset key bottom right\nplot ";
    const ControllerKind astsmc = controller_kind("astsmc");
    const Scenario& load =
        suite.problems[paper_controllers().size() + paper_index(astsmc)].scenario;
    const std::size_t phi = trajectory_column(astsmc, load, "phi"),
                      phihat = trajectory_column(astsmc, load, "phihat");
    body += fmt::format(
        "'data/{}.csv' skip 1 using 1:{} with lines lw 2 lc rgb 'black' title 'true φ', \\\n",
        traj_name("paper-load", astsmc, "paper"), phi);
    body += fmt::format(
        "     '' skip 1 using 1:{} with lines lw 2 lc rgb '#1f77b4' title 'estimate φ̂ (paper "
        "gains)'",
        phihat);
    if (fs::exists(out_dir + "/data/" +
                   traj_name("paper-load", controller_kind("astsmc"), "found") + ".csv"))
        body += fmt::format(
            ", \\\n     'data/{}.csv' skip 1 using 1:{} with lines lw 2 lc rgb '#d62728' title "
            "'estimate φ̂ (found gains)'",
            traj_name("paper-load", astsmc, "found"), phihat);
    render_plot(out_dir, "fig12_phihat", body);
    return {"fig12_phihat", "Fig 12: φ̂ against φ (ASTSMC, Scenario II)"};
}

std::vector<Figure> cost_figures(const std::string& out_dir, std::size_t seeds) {
    std::vector<Figure> figures;
    const auto& kControllers = paper_controllers();
    const std::size_t nc = kControllers.size();
    for (std::size_t ci = 0; ci < nc; ++ci) {
        const std::string c(controller_name(kControllers[ci]));
        const std::string fig_file = fmt::format("fig{:02}_cost_{}", 3 + ci, c);
        const std::string body = fmt::format(
            "set title 'Cost (ITAE) against iteration, {0}: median of {1} seeds, band = min to "
            "max' noenhanced\n"
            "set xlabel 'PSO iteration'\nset ylabel 'best ITAE so far (rad s^2)'\nset logscale y\n"
            "plot 'data/cost_paper-nominal_{0}.csv' skip 1 using 1:3:4 with filledcurves fc rgb "
            "'#1f77b4' fs transparent solid 0.2 notitle, \\\n"
            "     '' skip 1 using 1:2 with lines lw 2 lc rgb '#1f77b4' title 'paper-nominal "
            "(Scenario I)', \\\n"
            "     'data/cost_paper-load_{0}.csv' skip 1 using 1:3:4 with filledcurves fc rgb "
            "'#d62728' fs transparent solid 0.2 notitle, \\\n"
            "     '' skip 1 using 1:2 with lines lw 2 lc rgb '#d62728' title 'paper-load (Scenario "
            "II)'",
            c, seeds);
        render_plot(out_dir, fig_file, body);
        figures.push_back(
            {fig_file, fmt::format("Figs {}: cost against iteration for {}", 3 + ci, c)});
    }
    return figures;
}

}  // namespace

// The paper's controllers: those of the registry with Table 3 gains, in registry order.
const std::vector<ControllerKind>& paper_controllers() {
    static const std::vector<ControllerKind> kinds = [] {
        std::vector<ControllerKind> k;
        for (const auto& c : all_controllers())
            if (!c.paper_gains.empty()) k.push_back(c.kind);
        return k;
    }();
    return kinds;
}

PaperTables load_paper_tables() {
    const std::string path = shipped_dir(Shipped::paper) + "/tables.json";
    return {parse_strict_json(read_text_file(path, "paper tables file"), path)};
}

// The run with the median final cost among a problem's seeds (lower middle for an even count).
const RunRecord* median_run(const SuiteRun& run, std::size_t problem, std::size_t algorithm) {
    std::vector<const RunRecord*> rs = runs_of(run, problem, algorithm);
    if (rs.empty()) return nullptr;
    std::stable_sort(rs.begin(), rs.end(),
                     [](auto* a, auto* b) { return a->result.best_cost < b->result.best_cost; });
    return rs[(rs.size() - 1) / 2];
}

Suite reproduce_suite(const ReproduceOptions& o) {
    // The tuning runs: pso:paper (and pso:clerc, to judge w = 1.4) on the paper's controllers
    // (those with Table 3 gains) × 2 scenarios.
    Suite suite;
    suite.name = "reproduce";
    for (const char* sc : kScenarios)
        for (ControllerKind c : paper_controllers()) {
            SuiteProblem p;
            p.controller = c;
            p.scenario_path = shipped_dir(Shipped::scenarios) + "/" + sc + ".json";
            p.scenario = load_scenario(p.scenario_path);
            p.id = p.scenario.name + "/" + std::string(controller_name(c));
            p.lower = controller_info(c).lower;
            p.upper = controller_info(c).upper;
            suite.problems.push_back(std::move(p));
        }
    suite.algorithms = {"pso:paper", "pso:clerc"};
    suite.reference = "pso:paper";
    suite.seeds = seeds_1_to(o.seeds);
    suite.max_evals = o.max_evals;
    return suite;
}

std::vector<std::vector<double>> median_gains(const SuiteRun& run) {
    std::vector<std::vector<double>> found(run.suite.problems.size());
    for (std::size_t p = 0; p < run.suite.problems.size(); ++p)
        if (const auto* r = median_run(run, p, 0)) found[p] = r->result.best_x;
    return found;
}

std::string report_intro(const ReproduceOptions& o, double wall_time_s) {
    return "# The paper, reproduced\n\n" + fmt::format(
                                               "PSO as the paper's Table 1 (`pso:paper`: 30 "
                                               "particles, C1 = C2 = 2, w = 1.4) with {} "
                                               "evaluations, "
                                               "{} seeds per problem; the *median* run (by final "
                                               "ITAE) is the one reported, with the "
                                               "spread over "
                                               "seeds. Scenarios: `paper-nominal` (Scenario I) and "
                                               "`paper-load` (Scenario II, 0.1 N·m "
                                               "from 1 s); "
                                               "see data/scenarios. Tuning wall time {:.1f} s.\n\n",
                                               o.max_evals, o.seeds, wall_time_s);
}

ReportSection gains_table(const PaperTables& paper, const SuiteRun& run,
                          const std::vector<std::vector<double>>& found) {
    std::string md =
        "## Table 3: gains\n\n| controller | gains | paper | found, paper-nominal (median run) | "
        "found, paper-load (median run) | final ITAE over seeds, nominal (min – max) | load (min – "
        "max) |\n|---|---|---|---|---|---|---|\n";
    auto table3 = nlohmann::ordered_json::array();
    const auto& kControllers = paper_controllers();
    const std::size_t nc = kControllers.size();
    for (std::size_t ci = 0; ci < nc; ++ci) {
        const ControllerKind c = kControllers[ci];
        auto spread = [&](std::size_t p) {
            const std::vector<double> v = final_costs(runs_of(run, p, 0));
            if (v.empty()) return std::string("–");
            return fmt::format("{:.4g} – {:.4g}", *std::min_element(v.begin(), v.end()),
                               *std::max_element(v.begin(), v.end()));
        };
        md += fmt::format(
            "| {} | {} | {} | {} | {} | {} | {} |\n", controller_name(c),
            fmt::join(controller_info(c).gain_names, ", "), gains_text(paper.gains(c)),
            found[ci].empty() ? "–" : gains_text(found[ci]),
            found[nc + ci].empty() ? "–" : gains_text(found[nc + ci]), spread(ci), spread(nc + ci));
        table3.push_back({{"controller", std::string(controller_name(c))},
                          {"paper", paper.gains(c)},
                          {"found_nominal", found[ci]},
                          {"found_load", found[nc + ci]}});
    }
    return {md, table3};
}

ReportSection metric_table(const PaperTables& paper, const Suite& suite,
                           const std::vector<std::vector<double>>& found,
                           std::size_t scenario_index, const char* paper_table,
                           const std::string& title,
                           const std::vector<ControllerKind>& controllers) {
    const std::size_t nc = paper_controllers().size();
    std::string md = fmt::format(
        "\n## {}\n\n| controller | gains | settling time (s): paper | ours | steady-state "
        "error (°): paper | ours | "
        "RMSE (rad): paper | ours | ITAE | chattering ΣΔu (V) "
        "|\n|---|---|---|---|---|---|---|---|---|---|\n",
        title);
    auto rows = nlohmann::ordered_json::array();
    for (ControllerKind c : controllers) {
        const std::size_t p = scenario_index * nc + paper_index(c);
        const Scenario& sc = suite.problems[p].scenario;
        std::vector<Row> variants = {{"paper's gains", paper.gains(c), {}}};
        if (!found[p].empty()) variants.push_back({"found (pso:paper)", found[p], {}});
        for (auto& v : variants) {
            v.ev = evaluate_scenario(sc, c, v.gains);
            const auto& m = v.ev.metrics;
            md += fmt::format(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n", controller_name(c),
                v.label, fmt_opt(paper.metric(paper_table, c, "settling_time")),
                m ? fmt_opt(m->settling_time, "{:.3f}") : "diverged",
                fmt_opt(paper.metric(paper_table, c, "steady_state_error_deg")),
                m ? fmt::format("{:.3g}", m->steady_state_error_deg) : "–",
                fmt_opt(paper.metric(paper_table, c, "rmse")),
                m ? fmt::format("{:.4f}", m->rmse) : "–", m ? fmt::format("{:.4g}", m->itae) : "–",
                m ? fmt::format("{:.4g}", m->chattering) : "–");
            rows.push_back(
                {{"controller", std::string(controller_name(c))},
                 {"gains_label", v.label},
                 {"gains", v.gains},
                 {"scenario", sc.name},
                 {"cost", optional_number(v.ev.cost)},
                 {"metrics", m ? metrics_json(*m) : nlohmann::ordered_json(nullptr)},
                 {"paper",
                  {{"settling_time",
                    optional_number(paper.metric(paper_table, c, "settling_time"))},
                   {"steady_state_error_deg",
                    optional_number(paper.metric(paper_table, c, "steady_state_error_deg"))},
                   {"rmse", optional_number(paper.metric(paper_table, c, "rmse"))}}}});
        }
    }
    return {md, rows};
}

ReportSection w_comparison(const SuiteRun& run) {
    std::string md =
        "\n## Does w = 1.4 serve PSO? (`pso:paper` against `pso:clerc`, same seeds and budget)\n\n"
        "| problem | pso:paper median ITAE | pso:clerc median ITAE | Mann–Whitney p "
        "|\n|---|---|---|---|\n";
    auto wtable = nlohmann::ordered_json::array();
    for (std::size_t p = 0; p < run.suite.problems.size(); ++p) {
        const std::vector<double> a = final_costs(runs_of(run, p, 0)),
                                  b = final_costs(runs_of(run, p, 1));
        if (a.empty() || b.empty()) continue;
        const double pval = opt::stats::mann_whitney_u(a, b).p_two_sided;
        md += fmt::format("| {} | {:.5g} | {:.5g} | {:.3g} |\n", run.suite.problems[p].id,
                          opt::stats::median(a), opt::stats::median(b), pval);
        wtable.push_back({{"problem", run.suite.problems[p].id},
                          {"pso_paper_median", opt::stats::median(a)},
                          {"pso_clerc_median", opt::stats::median(b)},
                          {"p", pval}});
    }
    return {md, wtable};
}

void write_figure_data(const SuiteRun& run, const PaperTables& paper,
                       const std::vector<std::vector<double>>& found, const std::string& out_dir) {
    const std::string data = out_dir + "/data";
    const Suite& suite = run.suite;
    for (const auto& r : run.runs)
        if (!r.result.history.empty())
            write_file_atomically(fmt::format("{}/history_{}_{}_{}_seed{}.csv", data,
                                              suite.problems[r.problem].scenario.name,
                                              controller_name(suite.problems[r.problem].controller),
                                              r.algorithm == 0 ? "pso-paper" : "pso-clerc", r.seed),
                                  opt::history_csv(r.result));
    // cost against iteration: median and min-max over seeds, per controller and scenario
    for (std::size_t p = 0; p < suite.problems.size(); ++p) {
        const std::vector<const RunRecord*> rs = runs_of(run, p, 0);
        std::string csv = "iteration,median,min,max\n";
        std::size_t rows = 0;
        for (const auto* r : rs) rows = std::max(rows, r->result.history.size());
        for (std::size_t i = 0; i < rows; ++i) {
            std::vector<double> v;
            for (const auto* r : rs)
                if (i < r->result.history.size()) v.push_back(r->result.history[i].best_cost);
            csv += fmt::format("{},{:.10g},{:.10g},{:.10g}\n", i + 1, opt::stats::median(v),
                               *std::min_element(v.begin(), v.end()),
                               *std::max_element(v.begin(), v.end()));
        }
        write_file_atomically(
            fmt::format("{}/cost_{}_{}.csv", data, suite.problems[p].scenario.name,
                        controller_name(suite.problems[p].controller)),
            csv);
    }
    nlohmann::ordered_json trajectories;
    for (std::size_t p = 0; p < suite.problems.size(); ++p) {
        const auto& prob = suite.problems[p];
        for (const char* which : {"paper", "found"}) {
            const auto gains =
                std::string(which) == "paper" ? paper.gains(prob.controller) : found[p];
            if (gains.empty()) continue;
            std::vector<TrajectorySample> samples;
            rollout(prob.scenario, prob.controller, gains, prob.scenario.plant, &samples);
            const std::string name = traj_name(prob.scenario.name, prob.controller, which);
            write_file_atomically(data + "/" + name + ".csv",
                                  trajectory_csv(prob.controller, prob.scenario, samples, 10));
            trajectories[name] = trajectory_json(prob.controller, prob.scenario, samples);
        }
    }
    write_file_atomically(data + "/trajectories.json", trajectories.dump() + "\n");
}

std::vector<Figure> render_figures(const std::string& out_dir, const Suite& suite,
                                   std::size_t seeds) {
    std::vector<Figure> figures = cost_figures(out_dir, seeds);
    figures.push_back(response_figure(out_dir, "fig06_response_nominal", "paper-nominal",
                                      {controller_kind("smc"), controller_kind("stsmc")},
                                      "Fig 6: Scenario I responses, SMC and STSMC"));
    figures.push_back(control_figure(out_dir, "fig07_u_smc_nominal", "paper-nominal",
                                     controller_kind("smc"),
                                     "Fig 7: control signal, SMC, Scenario I"));
    figures.push_back(control_figure(out_dir, "fig08_u_stsmc_nominal", "paper-nominal",
                                     controller_kind("stsmc"),
                                     "Fig 8: control signal, STSMC, Scenario I"));
    figures.push_back(response_figure(
        out_dir, "fig09_response_load", "paper-load",
        {controller_kind("smc"), controller_kind("stsmc"), controller_kind("astsmc")},
        "Fig 9: Scenario II responses under a 0.1 N·m load from 1 s"));
    figures.push_back(control_figure(out_dir, "fig10_u_smc_load", "paper-load",
                                     controller_kind("smc"),
                                     "Fig 10: control signal, SMC, Scenario II"));
    figures.push_back(control_figure(out_dir, "fig11_u_stsmc_load", "paper-load",
                                     controller_kind("stsmc"),
                                     "Fig 11: control signal, STSMC, Scenario II"));
    figures.push_back(control_figure(out_dir, "fig11b_u_astsmc_load", "paper-load",
                                     controller_kind("astsmc"),
                                     "Fig 11b: control signal, ASTSMC, Scenario II"));
    figures.push_back(phihat_figure(out_dir, suite));
    return figures;
}

ReportSection figures_section(const std::vector<Figure>& figures) {
    std::string md =
        "\n## Figures\n\nEach PNG has its gnuplot script (`.gp`) beside it; the data are in "
        "`data/` (CSV, and "
        "`data/trajectories.json`).\n\n";
    auto figs = nlohmann::ordered_json::array();
    for (const auto& f : figures) {
        md += fmt::format("### {}\n\n![{}]({}.png)\n\n", f.caption, f.caption, f.file);
        figs.push_back(
            {{"file", f.file + ".png"}, {"script", f.file + ".gp"}, {"caption", f.caption}});
    }
    return {md, figs};
}

int run_reproduce(const ReproduceOptions& o, const std::atomic<bool>* cancel) {
    const PaperTables paper = load_paper_tables();
    std::error_code ec;
    fs::create_directories(o.out_dir + "/data", ec);
    if (ec) throw UsageError("--out", o.out_dir + ": cannot create: " + ec.message());
    const Suite suite = reproduce_suite(o);
    const SuiteRun run = run_suite(suite, o.threads, cancel, !o.quiet);
    const auto found = median_gains(run);

    nlohmann::ordered_json report;
    report["seeds"] = suite.seeds;
    report["max_evals"] = o.max_evals;
    report["wall_time_s"] = run.wall_time_s;
    std::string md = report_intro(o, run.wall_time_s);
    const auto add = [&](const char* key, ReportSection section) {
        md += section.markdown;
        report[key] = std::move(section.json);
    };
    add("table3", gains_table(paper, run, found));
    add("table4",
        metric_table(
            paper, suite, found, 0, "table4_nominal", "Table 4: Scenario I (`paper-nominal`)",
            {controller_kind("stsmc"), controller_kind("smc"), controller_kind("astsmc")}));
    add("table5",
        metric_table(
            paper, suite, found, 1, "table5_load", "Table 5: Scenario II (`paper-load`)",
            {controller_kind("astsmc"), controller_kind("stsmc"), controller_kind("smc")}));
    md +=
        "\nSettling time: 2 % band of the step; steady-state error: mean |e| over the last 0.5 s "
        "(docs/model.md §7). "
        "The paper does not state its reference, horizon or load, so its numbers are context, not "
        "a target.\n";

    add("w_comparison", w_comparison(run));
    write_figure_data(run, paper, found, o.out_dir);
    add("figures", figures_section(render_figures(o.out_dir, suite, o.seeds)));
    write_file_atomically(o.out_dir + "/report.md", md);
    write_file_atomically(o.out_dir + "/report.json", report.dump(2) + "\n");
    if (!o.quiet) std::fputs(md.substr(0, md.find("\n## Figures")).c_str(), stdout);
    std::printf("\nreport: %s/report.md\n", o.out_dir.c_str());
    return run.interrupted ? 130 : kExitOk;
}

}  // namespace pendulum::app
