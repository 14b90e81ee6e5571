#pragma once
// Figures through gnuplot: each PNG has its .gp script beside it, reading CSV files beside it,
// so a user can restyle a figure and re-run `gnuplot NAME.gp` in that folder.
#include <string>
#include <utility>
#include <vector>

namespace pendulum::app {

bool gnuplot_available();

// Writes DIR/NAME.gp (a pngcairo preamble + `body`) and runs gnuplot in DIR to make NAME.png.
// Returns false (and logs a warning) when gnuplot is missing or fails; never throws for that.
bool render_plot(const std::string& dir, const std::string& name, const std::string& body,
                 int width = 900, int height = 560);

// The gnuplot lines that fit the y axis to a window of time: `stats` over each (file, column
// expression) for t (column 1) in [t0, t1] ("*" for open ends; gnuplot expressions allowed),
// then a yrange with 8 % of slack. So a panel is scaled to the part of the run it is about,
// not to a transient drawn in another panel.
std::string fit_y(const std::vector<std::pair<std::string, std::string>>& curves,
                  const std::string& t0, const std::string& t1);

// Quotes a string for a gnuplot script ('...').
std::string gp_quote(const std::string& s);

}  // namespace pendulum::app
