#pragma once
// Report figures: a Figure of one or more vertically stacked Axes, drawn with cairo to
// PNG (image surface) or SVG (vector surface), chosen by the file extension.
//
//   twin::plot::Figure fig({.share_x = true, .title = "J-turn, 18 km/h"});
//   auto& ax = fig.add_axes();
//   ax.band(s, lo, hi, {.label = "measured, 95 % CI", .color = Color::rgb(0x1f77b4)});
//   ax.line(s, model, {.label = "model", .color = Color::rgb(0xd62728)});
//   ax.set_xlabel("distance [m]").set_ylabel("yaw rate [rad/s]");
//   fig.save("yaw_rate.png");
//
// Units: every size is in pixels of the PNG (width x height, default 1000 x 600); the SVG
// has the same layout at 72 / dpi points per pixel (default dpi 100: 10 x 6 in).
// Data: copied at the call, so the caller's buffers may go away. NaN or Inf in x or y
// (and values <= 0 on a log10 axis) break the line: the points on either side are not
// joined. Series with more points than twice the plot width are drawn decimated: the
// points that fall in one pixel column are replaced by the first, the minimum, the
// maximum and the last of them, in their order, which draws the same envelope (a single
// spike in 10^6 samples still shows) at a cost of O(points) and a few thousand segments.
// Axis ranges: set_xlim / set_ylim, else the finite data (and bands) with a 4 % margin;
// a constant or single-valued range is widened (+-10 % of the value, +-1 around 0; a
// factor sqrt(10) on log axes); an empty axes has [0, 1] (log: [1, 10]).
// Errors: std::invalid_argument for bad calls (mismatched lengths, limits not finite
// and increasing, log limits <= 0, shared x over different x scales, an extension other
// than .png or .svg);
// std::runtime_error when cairo cannot write the file (message names the path).
// The library draws with cairo's toy text API ("sans"); it does not depend on
// twin/metrics.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "twin/plot/ticks.hpp"

namespace twin::plot {

struct Color {
  double r = 0.0, g = 0.0, b = 0.0, a = 1.0;  // each in [0, 1]
  static Color rgb(std::uint32_t hex, double alpha = 1.0) {
    return {((hex >> 16) & 0xff) / 255.0, ((hex >> 8) & 0xff) / 255.0, (hex & 0xff) / 255.0, alpha};
  }
};

// The colour cycle of series without an explicit colour (matplotlib's "tab10").
const std::vector<Color>& default_colors();

enum class LineStyle { solid, dashed, dotted, dash_dot, none };  // none: markers only
enum class Marker { none, circle, square, triangle, cross, plus };
enum class Scale { linear, log10 };
// best: the corner where the legend hides the fewest data points (matplotlib's "best").
enum class LegendLocation { best, upper_right, upper_left, lower_right, lower_left, hidden };

struct LineOptions {
  std::string label{};           // legend entry; empty: not in the legend
  std::optional<Color> color{};  // default: next colour of the cycle
  double width = 1.5;            // px
  LineStyle style = LineStyle::solid;
  Marker marker = Marker::none;
  double marker_size = 6.0;      // px, full width of the marker
};

struct BandOptions {
  std::string label{};           // legend entry; empty: not in the legend
  std::optional<Color> color{};  // default: next colour of the cycle
  double opacity = 0.25;         // fill alpha, multiplied with the colour's alpha
};

// The pixel geometry of one Axes as save() draws it, and its data-to-pixel mapping.
struct AxesLayout {
  double left = 0.0, top = 0.0, width = 0.0, height = 0.0;  // plot area, px (y down)
  double x_lo = 0.0, x_hi = 1.0, y_lo = 0.0, y_hi = 1.0;    // data range shown
  Scale x_scale = Scale::linear, y_scale = Scale::linear;
  Ticks x_ticks, y_ticks;
  bool x_tick_labels = true;  // false on the upper axes of a shared-x stack
  double x_to_px(double x) const;  // column (left edge of the plot area = left)
  double y_to_px(double y) const;  // row (top of the plot area = top)
};

class Axes {
 public:
  // A line (and/or markers) through (x_i, y_i); x and y equally long (else
  // std::invalid_argument). An empty series draws nothing.
  Axes& line(std::span<const double> x, std::span<const double> y, const LineOptions& options = {});
  // A shaded band between lower_i and upper_i at x_i (all equally long), e.g. a
  // confidence band; a non-finite value at i leaves a gap.
  Axes& band(std::span<const double> x, std::span<const double> lower,
             std::span<const double> upper, const BandOptions& options = {});
  // Reference lines across the whole plot area (limits, zero); they do not move the range.
  Axes& hline(double y, const LineOptions& options = {});
  Axes& vline(double x, const LineOptions& options = {});

  Axes& set_title(std::string title);
  Axes& set_xlabel(std::string label);  // with the unit: "time [s]"
  Axes& set_ylabel(std::string label);
  Axes& set_xscale(Scale s);
  Axes& set_yscale(Scale s);
  Axes& set_xlim(double lo, double hi);  // finite, lo < hi, > 0 on a log axis (checked at save)
  Axes& set_ylim(double lo, double hi);
  Axes& set_grid(bool on);               // default on: major ticks, and minor ones on log axes
  Axes& set_legend(LegendLocation where);  // default best (drawn when any entry has a label)

  struct Series;  // stored data of one line, band or reference line (figure.cpp)

 private:
  friend class Figure;
  friend struct AxesAccess;  // figure.cpp's drawing code
  Axes();
  Color next_color();
  std::vector<std::shared_ptr<const Series>> series_;
  std::string title_, xlabel_, ylabel_;
  Scale xscale_ = Scale::linear, yscale_ = Scale::linear;
  std::optional<std::pair<double, double>> xlim_, ylim_;
  bool grid_ = true;
  LegendLocation legend_ = LegendLocation::best;
  std::size_t color_index_ = 0;
};

struct FigureOptions {
  int width = 1000;        // px
  int height = 600;        // px
  double dpi = 100.0;      // pixels per inch, for the SVG size in points
  bool share_x = false;    // one x range (and scale) for all axes; x ticks labelled on the lowest only
  std::string title{};     // above all axes
};

class Figure {
 public:
  explicit Figure(FigureOptions options = {});  // throws if width, height or dpi is <= 0
  // A new Axes below the existing ones; the reference stays valid as long as the Figure.
  Axes& add_axes();
  Axes& axes(std::size_t i);  // std::out_of_range past the end
  std::size_t axes_count() const { return axes_.size(); }
  Figure& set_title(std::string title);
  const FigureOptions& options() const { return options_; }

  // Where each Axes lands and which ranges and ticks it shows (what save() draws).
  // A Figure without Axes has none and saves a blank page with its title.
  std::vector<AxesLayout> layout() const;
  // Writes a PNG (".png") or an SVG (".svg"), extension case-insensitive; any other
  // extension is refused with std::invalid_argument before any file is touched.
  void save(const std::filesystem::path& path) const;

 private:
  FigureOptions options_;
  std::vector<std::unique_ptr<Axes>> axes_;
};

}  // namespace twin::plot
