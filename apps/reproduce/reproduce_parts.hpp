#pragma once
// The parts of `tuner reproduce` (reproduce.cpp), each tested on its own
// (tests/test_reproduce_parts.cpp): the suite it runs, the median runs' gains, the report's
// sections (Table 3's gains, Tables 4-5's metrics, the w = 1.4 comparison, the figures' list),
// the figures' data files and gnuplot figures. run_reproduce strings them together.
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/reproduce/reproduce.hpp"
#include "apps/suite/suite.hpp"
#include "core/json_reader.hpp"

namespace pendulum::app {

// The paper's numbers (data/paper/tables.json): Table 3's gains, Tables 4 and 5's metrics.
struct PaperTables {
    Json json;
    std::vector<double> gains(ControllerKind c) const {
        std::vector<double> g;
        for (const auto& name : controller_info(c).gain_names)
            g.push_back(json["table3_gains"][std::string(controller_name(c))][name].get<double>());
        return g;
    }
    std::optional<double> metric(const char* table, ControllerKind c, const char* m) const {
        const auto& t = json[table];
        const std::string name(controller_name(c));
        if (!t.contains(name)) return std::nullopt;
        return t[name][m].get<double>();
    }
};
PaperTables load_paper_tables();

// The paper's controllers: those of the registry with Table 3 gains, in registry order.
const std::vector<ControllerKind>& paper_controllers();

// A piece of the report: its Markdown and its value in report.json.
struct ReportSection {
    std::string markdown;
    nlohmann::ordered_json json;
};

// pso:paper and pso:clerc on paper-nominal and paper-load × the paper's controllers
// (problem index: scenario × controllers + the controller's place), the paper's default boxes.
Suite reproduce_suite(const ReproduceOptions& o);
// The run with the median final cost among a problem's seeds (lower middle for an even count);
// nullptr when none made an evaluation.
const RunRecord* median_run(const SuiteRun& run, std::size_t problem, std::size_t algorithm);
// Per problem, the best gains of pso:paper's median run (empty when it has none).
std::vector<std::vector<double>> median_gains(const SuiteRun& run);

std::string report_intro(const ReproduceOptions& o, double wall_time_s);
// Table 3: the paper's gains beside the median runs', with the final costs' spread over seeds.
ReportSection gains_table(const PaperTables& paper, const SuiteRun& run,
                          const std::vector<std::vector<double>>& found);
// Table 4 or 5: the transient metrics of the paper's and the found gains on one scenario.
ReportSection metric_table(const PaperTables& paper, const Suite& suite,
                           const std::vector<std::vector<double>>& found,
                           std::size_t scenario_index, const char* paper_table,
                           const std::string& title,
                           const std::vector<ControllerKind>& controllers);
// pso:paper against pso:clerc per problem: medians and the two-sided Mann–Whitney p.
ReportSection w_comparison(const SuiteRun& run);

// The paper's findings, each with a verdict computed from the run's own numbers.
enum class Verdict { holds, does_not_hold, depends };
const char* verdict_name(Verdict v);
struct Finding {
    std::string claim, evidence;
    Verdict verdict;
};
// ASTSMC's estimate φ̂ along a trajectory: its mean from t = 0.5 s until the load arrives (the
// first sample with φ ≠ 0; NaN when the window is empty), and its last value with the true φ's.
struct PhiHatSummary {
    double before_load = std::numeric_limits<double>::quiet_NaN();
    double end = 0.0, phi_end = 0.0;
};
PhiHatSummary summarise_phihat(const std::vector<TrajectorySample>& samples,
                               std::size_t phihat_trace);
struct FindingsInput {
    nlohmann::ordered_json table4, table5, w_comparison;  // the sections' report.json values
    double load_onset = 1.0;                              // paper-load's step, s
    std::optional<PhiHatSummary> phihat_paper, phihat_found;
};
// Rules (written down in README "What holds and what does not"): far less chattering = 10×;
// settling and RMSE both lower = holds, one = depends; STSMC loses the reference when it settles
// after the load's onset, ASTSMC keeps it when it settles before; a steady-state error within a
// factor of two of the paper's; φ̂ within 20 % of φ at the end; the paper's gains optimal unless
// a median run has 1 % lower ITAE; w = 1.4 serves unless pso:clerc is better with p < 0.05.
std::vector<Finding> findings(const FindingsInput& in);
ReportSection findings_section(const std::vector<Finding>& findings);

// data/: every run's history, the cost-against-iteration bands, the trajectories (CSV and JSON).
void write_figure_data(const SuiteRun& run, const PaperTables& paper,
                       const std::vector<std::vector<double>>& found, const std::string& out_dir);
struct Figure {
    std::string file, caption;  // file without its .png / .gp ending
};
// Figures 3-12 from data/ (gnuplot; skipped with a warning when it is absent).
std::vector<Figure> render_figures(const std::string& out_dir, const Suite& suite,
                                   std::size_t seeds);
ReportSection figures_section(const std::vector<Figure>& figures);

}  // namespace pendulum::app
