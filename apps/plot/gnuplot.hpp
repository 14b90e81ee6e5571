#pragma once
// Figures through gnuplot: each PNG has its .gp script beside it, reading CSV files beside it,
// so a user can restyle a figure and re-run `gnuplot NAME.gp` in that folder.
#include <string>

namespace pendulum::app {

bool gnuplot_available();

// Writes DIR/NAME.gp (a pngcairo preamble + `body`) and runs gnuplot in DIR to make NAME.png.
// Returns false (and logs a warning) when gnuplot is missing or fails; never throws for that.
bool render_plot(const std::string& dir, const std::string& name, const std::string& body,
                 int width = 900, int height = 560);

// Quotes a string for a gnuplot script ('...').
std::string gp_quote(const std::string& s);

}  // namespace pendulum::app
