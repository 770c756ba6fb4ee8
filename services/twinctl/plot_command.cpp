// `twinctl plot`: columns of one or more files (simulate output, sessions, CSV tables)
// overlaid in stacked panels, one panel per --y column, one line per file; PNG or SVG.
// For looking at simulate runs and for the studies' figures (docs/studies).
#include "services/twinctl/plot_command.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "services/twinctl/series_input.hpp"
#include "twin/plot/figure.hpp"

namespace twin::services {
namespace {

constexpr const char* kPrefix = "twinctl plot: ";

struct PlotOptions {
  std::vector<std::string> files;
  std::vector<std::string> labels;  // per file ("" : the file name)
  std::vector<std::string> y;       // one panel each
  std::vector<std::string> ylabels;  // per panel ("" : the column)
  std::string x = "t";              // the abscissa column (strictly increasing)
  std::string xlabel;               // default: "time [s]" for t, else the column
  std::string title, out;
  std::string topic;
  double from = -std::numeric_limits<double>::infinity(), to = std::numeric_limits<double>::infinity();
  bool markers = false;
  int width = 1000, height = 0;     // px; height 0: 220 per panel + 80
};

int run_plot(const PlotOptions& o) {
  if (!o.labels.empty() && o.labels.size() != o.files.size()) {
    std::fprintf(stderr, "%s--label given %zu times for %zu files (give one per file, or none)\n", kPrefix,
                 o.labels.size(), o.files.size());
    return 2;
  }
  if (!o.ylabels.empty() && o.ylabels.size() != o.y.size()) {
    std::fprintf(stderr, "%s--ylabel given %zu times for %zu --y columns\n", kPrefix, o.ylabels.size(), o.y.size());
    return 2;
  }
  if (!(o.from < o.to)) {
    std::fprintf(stderr, "%s--from must be below --to\n", kPrefix);
    return 2;
  }
  plot::FigureOptions fo;
  fo.width = o.width;
  fo.height = o.height > 0 ? o.height : 80 + 220 * static_cast<int>(o.y.size());
  fo.share_x = true;
  fo.title = o.title;
  plot::Figure fig(fo);
  for (std::size_t p = 0; p < o.y.size(); ++p) {
    auto& ax = fig.add_axes();
    ax.set_ylabel(o.ylabels.empty() ? o.y[p] : o.ylabels[p]);
    if (p + 1 == o.y.size()) ax.set_xlabel(!o.xlabel.empty() ? o.xlabel : o.x == "t" ? "time [s]" : o.x);
  }
  SeriesInputOptions so;
  so.time_column = o.x;
  so.allow_gaps = true;  // tables of a study, thinned outputs
  so.topic = o.topic;
  for (std::size_t f = 0; f < o.files.size(); ++f) {
    std::vector<Series> series;
    try {
      series = load_series(o.files[f], o.y, so);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s%s\n", kPrefix, e.what());
      return 2;
    }
    const std::string label =
        o.labels.empty() ? std::filesystem::path(o.files[f]).filename().string() : o.labels[f];
    for (std::size_t p = 0; p < series.size(); ++p) {
      const Series& s = series[p];
      std::vector<double> x, y;
      for (std::size_t i = 0; i < s.v.size(); ++i) {
        const double xi = static_cast<double>(s.t_ns[i]) * 1e-9;  // the column's own values
        if (xi >= o.from && xi < o.to) {
          x.push_back(xi);
          y.push_back(s.v[i]);
        }
      }
      if (x.empty()) {
        std::fprintf(stderr, "%s%s: no sample of '%s' in the range given\n", kPrefix, o.files[f].c_str(),
                     o.y[p].c_str());
        return 2;
      }
      plot::LineOptions lo;
      lo.label = label;
      if (o.markers) lo.marker = plot::Marker::circle;
      fig.axes(p).line(x, y, lo);
    }
  }
  try {
    fig.save(o.out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s%s: %s\n", kPrefix, o.out.c_str(), e.what());
    return 2;
  }
  return 0;
}

}  // namespace

void add_plot_command(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<PlotOptions>();
  CLI::App* c = app.add_subcommand(
      "plot",
      "columns of one or more files overlaid: one panel per --y column, one line per file (PNG or SVG)");
  c->footer(
      "FILE: a simulate output (.csv or .mcap), a session manifest (.yaml: columns are channel names), a plain\n"
      ".csv with a header (any numeric table: --x names the abscissa column, strictly increasing) or a .mat file.\n"
      "Values are plotted as stored (no unit conversion).\n\n"
      "Example: twinctl plot run6.csv run11.csv --label '6 km/h' --label '11 km/h' --y out:handlebar_acc.y "
      "--from 1.8 --to 5.4 --out handlebar.png");
  c->add_option("files", opts->files, "files to plot")->required();
  c->add_option("--y", opts->y, "a column to plot (one panel each; repeat for more panels)")->required();
  c->add_option("--x", opts->x, "abscissa column (default t: time, s)")->capture_default_str();
  c->add_option("--label", opts->labels, "legend label per file, in order (default: the file name)");
  c->add_option("--ylabel", opts->ylabels, "axis label per --y panel, with its unit (default: the column name)");
  c->add_option("--xlabel", opts->xlabel, "abscissa label (default: time [s], or the --x column)");
  c->add_option("--from", opts->from, "first abscissa value shown");
  c->add_option("--to", opts->to, "abscissa values shown below this");
  c->add_option("--title", opts->title, "figure title");
  c->add_option("--topic", opts->topic, ".mcap: topic of the JSON messages");
  c->add_flag("--markers", opts->markers, "draw a marker at each sample (tables of a study)");
  c->add_option("--width", opts->width, "px")->capture_default_str()->check(CLI::Range(200, 8000));
  c->add_option("--height", opts->height, "px (default: 80 + 220 per panel)")->check(CLI::Range(0, 8000));
  c->add_option("--out", opts->out, "OUT.png or OUT.svg")->required();
  c->callback([opts, &exit_code] { exit_code = run_plot(*opts); });
}

}  // namespace twin::services
