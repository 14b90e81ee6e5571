#pragma once
// `tuner export` (README "Exporting a controller to the rig") and tuner's --export-c: a controller
// with its gains, as C for the rig (apps/export/c_export.hpp).
#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/controller.hpp"
#include "core/scenario.hpp"

namespace pendulum::exporter {

struct ExportCommand {
    CLI::App* command = nullptr;
    std::string controller, gains, scenario = "paper-nominal", format = "c", out_dir;
};

std::unique_ptr<ExportCommand> add_export_command(CLI::App& app);

// The exit code when `tuner export` was given, else std::nullopt. Bad input is a UsageError
// naming the flag (exit 2).
std::optional<int> run_export_command(const ExportCommand& command);

// --export-c DIR of a tuning run: checks up front that DIR can be written (UsageError naming
// `flag`), so a bad folder fails before the run, not after it.
void check_export_dir(const std::string& flag, const std::string& dir);
// Writes the C of `gains` into DIR; the files' paths, for the summary.
std::vector<std::string> export_c(const std::string& dir, ControllerKind controller,
                                  const std::vector<double>& gains, const Scenario& scenario);

}  // namespace pendulum::exporter
