#include "apps/plot/gnuplot.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <cstdlib>

#include "core/atomic_file.hpp"

namespace pendulum::app {

namespace {
std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}
}  // namespace

bool gnuplot_available() {
    static const bool available = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
    return available;
}

std::string gp_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
    return out + "'";
}

std::string fit_y(const std::vector<std::pair<std::string, std::string>>& curves,
                  const std::string& t0, const std::string& t1) {
    std::string gp = "lo = 1e300; hi = -1e300\n";
    for (const auto& [file, expr] : curves)
        gp += fmt::format(
            "stats [{}:{}][*:*] '{}' skip 1 using 1:({}) nooutput\n"
            "lo = STATS_min_y < lo ? STATS_min_y : lo; hi = STATS_max_y > hi ? STATS_max_y : hi\n",
            t0, t1, file, expr);
    gp +=
        "pad = 0.08 * (hi - lo) + 1e-9 * (abs(hi) + abs(lo)) + 1e-12\n"
        "set yrange [lo - pad : hi + pad]\n";
    return gp;
}

bool render_plot(const std::string& dir, const std::string& name, const std::string& body,
                 int width, int height) {
    const std::string script = fmt::format(
        "# {0}.gp: run `gnuplot {0}.gp` in this folder to redraw {0}.png\n"
        "set terminal pngcairo size {1},{2} enhanced font 'DejaVu Sans,11'\n"
        "set output '{0}.png'\n"
        "set datafile separator ','\n"
        "set key outside right top\n"
        "set grid\n"
        "{3}\n",
        name, width, height, body);
    write_file_atomically(dir + "/" + name + ".gp", script);
    if (!gnuplot_available()) {
        spdlog::warn("gnuplot not found: wrote {}/{}.gp but no picture", dir, name);
        return false;
    }
    const std::string cmd = fmt::format("cd {} && gnuplot {} >/dev/null 2>&1", shell_quote(dir),
                                        shell_quote(name + ".gp"));
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
        spdlog::warn("gnuplot failed on {}/{}.gp (status {})", dir, name, rc);
        return false;
    }
    return true;
}

}  // namespace pendulum::app
