#include "apps/export/export_cli.hpp"

#include <cstdio>
#include <filesystem>

#include "apps/common/app_common.hpp"
#include "apps/export/c_export.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"

namespace pendulum::exporter {

std::unique_ptr<ExportCommand> add_export_command(CLI::App& app) {
    auto command = std::make_unique<ExportCommand>();
    ExportCommand& c = *command;
    c.command = app.add_subcommand(
        "export", "write a controller with its gains as dependency-free C99 for the rig");
    c.command->add_option("--controller", c.controller, controller_names_text() + " (required)");
    c.command->add_option("--gains", c.gains,
                          "comma-separated gains in the controller's order (required)");
    c.command
        ->add_option("--scenario", c.scenario,
                     "the scenario whose nominal plant, dt and u_max are baked in (a "
                     "shipped name or a file; zoh mode)")
        ->capture_default_str();
    c.command->add_option("--format", c.format, "output format: c")->capture_default_str();
    c.command->add_option("--out", c.out_dir,
                          "folder for NAME.h, NAME.c and README.md (created; required)");
    return command;
}

void check_export_dir(const std::string& flag, const std::string& dir) {
    if (dir.empty()) throw app::UsageError(flag, "empty path");
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw app::UsageError(flag, dir + ": cannot create the folder: " + ec.message());
    app::check_output_flag(flag, dir + "/README.md");
}

std::vector<std::string> export_c(const std::string& dir, ControllerKind controller,
                                  const std::vector<double>& gains, const Scenario& scenario) {
    const CFiles files = generate_c(controller, gains, scenario);
    write_c_files(dir, files);
    return {dir + "/" + files.stem + ".h", dir + "/" + files.stem + ".c", dir + "/README.md"};
}

std::optional<int> run_export_command(const ExportCommand& c) {
    if (!c.command || !c.command->parsed()) return std::nullopt;
    if (c.controller.empty())
        throw app::UsageError("--controller", "is required (" + controller_names_text() + ")");
    const ControllerKind kind = app::parse_controller_flag("--controller", c.controller);
    if (c.gains.empty()) throw app::UsageError("--gains", "is required");
    const std::vector<double> gains = app::parse_gains_flag("--gains", c.gains, kind);
    const Scenario scenario = app::load_scenario_flag("--scenario", c.scenario);
    if (c.format != "c") throw app::UsageError("--format", "'" + c.format + "': only c is known");
    if (c.out_dir.empty()) throw app::UsageError("--out", "is required");
    CFiles files;
    try {
        files = generate_c(kind, gains, scenario);
    } catch (const InputError& e) {
        throw app::UsageError("--scenario", e.what());
    }
    check_export_dir("--out", c.out_dir);
    try {
        write_c_files(c.out_dir, files);
    } catch (const InputError& e) {
        throw app::UsageError("--out", e.what());
    } catch (const OutputError& e) {
        throw app::WriteError("--out", e.what());
    }
    std::printf("%s/%s.h\n%s/%s.c\n%s/README.md\n", c.out_dir.c_str(), files.stem.c_str(),
                c.out_dir.c_str(), files.stem.c_str(), c.out_dir.c_str());
    return app::kExitOk;
}

}  // namespace pendulum::exporter
