#include "twin/plot/figure.hpp"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <tuple>

#include "twin/plot/decimate.hpp"

namespace twin::plot {

// ---------------------------------------------------------------------------------------
// Stored series.

struct Axes::Series {
  enum class Kind { line, band, hline, vline };
  Kind kind = Kind::line;
  std::vector<double> x, y, y2;  // band: y lower, y2 upper
  double value = 0.0;            // hline: y, vline: x
  LineOptions line;
  BandOptions band;
  Color color;
};

// What figure.cpp's free functions may read of an Axes.
struct AxesAccess {
  static const Axes& of(const std::unique_ptr<Axes>& a) { return *a; }
  static const auto& series(const Axes& a) { return a.series_; }
  static const std::string& title(const Axes& a) { return a.title_; }
  static const std::string& xlabel(const Axes& a) { return a.xlabel_; }
  static const std::string& ylabel(const Axes& a) { return a.ylabel_; }
  static Scale xscale(const Axes& a) { return a.xscale_; }
  static Scale yscale(const Axes& a) { return a.yscale_; }
  static const auto& xlim(const Axes& a) { return a.xlim_; }
  static const auto& ylim(const Axes& a) { return a.ylim_; }
  static bool grid(const Axes& a) { return a.grid_; }
  static LegendLocation legend(const Axes& a) { return a.legend_; }
};

const std::vector<Color>& default_colors() {
  static const std::vector<Color> c{Color::rgb(0x1f77b4), Color::rgb(0xff7f0e), Color::rgb(0x2ca02c),
                                    Color::rgb(0xd62728), Color::rgb(0x9467bd), Color::rgb(0x8c564b),
                                    Color::rgb(0xe377c2), Color::rgb(0x7f7f7f), Color::rgb(0xbcbd22),
                                    Color::rgb(0x17becf)};
  return c;
}

namespace {

using Series = Axes::Series;
using Kind = Series::Kind;

// Font sizes and spacings, px.
constexpr double font_tick = 12.0, font_label = 14.0, font_title = 15.0, font_fig_title = 17.0;
constexpr double font_legend = 12.0;
constexpr double pad = 10.0, tick_len = 5.0, minor_len = 3.0, tick_gap = 4.0;

void check_lengths(std::size_t a, std::size_t b, const char* what, const std::string& label) {
  if (a != b) {
    throw std::invalid_argument(std::string("twin::plot::Axes::") + what + ": x has " + std::to_string(a) +
                                " points, y has " + std::to_string(b) +
                                (label.empty() ? std::string() : " (series '" + label + "')"));
  }
}

void check_limits(double lo, double hi, const char* what) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) {
    throw std::invalid_argument(std::string("twin::plot::Axes::") + what +
                                ": limits must be finite with lo < hi, got " + std::to_string(lo) +
                                ", " + std::to_string(hi));
  }
}

bool usable(double v, Scale s) { return std::isfinite(v) && (s == Scale::linear || v > 0.0); }

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(hi >= lo); }
};

Range data_range(const Axes& a, bool x_axis, Scale scale) {
  Range r;
  for (const auto& s : AxesAccess::series(a)) {
    if (s->kind == Kind::hline || s->kind == Kind::vline) continue;
    const std::size_t n = s->x.size();
    for (std::size_t i = 0; i < n; ++i) {
      // A point counts only where it is drawn: x and y (both band edges) usable.
      const bool xu = usable(s->x[i], x_axis ? scale : Scale::linear);
      if (x_axis) {
        if (xu && std::isfinite(s->y[i]) && (s->kind != Kind::band || std::isfinite(s->y2[i]))) r.add(s->x[i]);
      } else if (std::isfinite(s->x[i])) {
        if (usable(s->y[i], scale)) r.add(s->y[i]);
        if (s->kind == Kind::band && usable(s->y2[i], scale)) r.add(s->y2[i]);
      }
    }
  }
  return r;
}

// Margin and widening of a data range (see the header).
std::pair<double, double> finish_range(Range r, Scale scale) {
  if (scale == Scale::log10) {
    if (r.empty()) return {1.0, 10.0};
    double lo = std::log10(r.lo), hi = std::log10(r.hi);
    if (hi - lo < 1e-12 * std::max(1.0, std::abs(lo))) {
      lo -= 0.5;
      hi += 0.5;
    } else {
      const double m = 0.04 * (hi - lo);
      lo -= m;
      hi += m;
    }
    return {std::pow(10.0, lo), std::pow(10.0, hi)};
  }
  if (r.empty()) return {0.0, 1.0};
  double lo = r.lo, hi = r.hi;
  if (hi - lo <= 1e-12 * std::max(std::abs(lo), std::abs(hi))) {
    const double d = lo == 0.0 ? 1.0 : 0.1 * std::abs(lo);
    return {lo - d, hi + d};
  }
  const double m = 0.04 * (hi - lo);
  return {lo - m, hi + m};
}

double axis_t(double v, Scale s) { return s == Scale::log10 ? std::log10(v) : v; }

Ticks make_ticks(double lo, double hi, Scale s, int target) {
  return s == Scale::log10 ? log_ticks(lo, hi, target) : linear_ticks(lo, hi, target);
}

struct TextBox {
  double width = 0.0, height = 0.0, y_bearing = 0.0, x_bearing = 0.0;
};

void set_font(cairo_t* cr, double size, bool bold = false) {
  cairo_select_font_face(cr, "sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

TextBox measure(cairo_t* cr, const std::string& s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return {e.x_advance, e.height, e.y_bearing, e.x_bearing};
}

// Draws s with its anchor at (x, y): ax = 0 left, 0.5 centre, 1 right; ay likewise from
// the top of the ink (0) to its bottom (1).
void draw_text(cairo_t* cr, const std::string& s, double x, double y, double ax, double ay) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - ax * e.x_advance, y - e.y_bearing - ay * e.height);
  cairo_show_text(cr, s.c_str());
}

void set_color(cairo_t* cr, const Color& c, double alpha_scale = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a * alpha_scale);
}

void set_dash(cairo_t* cr, LineStyle style, double width) {
  const double w = std::max(1.0, width);
  switch (style) {
    case LineStyle::dashed: {
      const double d[] = {6.0 * w, 4.0 * w};
      cairo_set_dash(cr, d, 2, 0.0);
      break;
    }
    case LineStyle::dotted: {
      const double d[] = {1.0 * w, 2.5 * w};
      cairo_set_dash(cr, d, 2, 0.0);
      break;
    }
    case LineStyle::dash_dot: {
      const double d[] = {6.0 * w, 3.0 * w, 1.0 * w, 3.0 * w};
      cairo_set_dash(cr, d, 4, 0.0);
      break;
    }
    default: cairo_set_dash(cr, nullptr, 0, 0.0);
  }
}

void draw_marker(cairo_t* cr, Marker m, double x, double y, double size) {
  const double r = size / 2.0;
  switch (m) {
    case Marker::circle:
      cairo_new_sub_path(cr);
      cairo_arc(cr, x, y, r, 0.0, 2.0 * std::numbers::pi);
      cairo_fill(cr);
      break;
    case Marker::square:
      cairo_rectangle(cr, x - r, y - r, size, size);
      cairo_fill(cr);
      break;
    case Marker::triangle:
      cairo_move_to(cr, x, y - r);
      cairo_line_to(cr, x + r, y + r);
      cairo_line_to(cr, x - r, y + r);
      cairo_close_path(cr);
      cairo_fill(cr);
      break;
    case Marker::cross:
      cairo_move_to(cr, x - r, y - r);
      cairo_line_to(cr, x + r, y + r);
      cairo_move_to(cr, x - r, y + r);
      cairo_line_to(cr, x + r, y - r);
      cairo_stroke(cr);
      break;
    case Marker::plus:
      cairo_move_to(cr, x - r, y);
      cairo_line_to(cr, x + r, y);
      cairo_move_to(cr, x, y - r);
      cairo_line_to(cr, x, y + r);
      cairo_stroke(cr);
      break;
    case Marker::none: break;
  }
}

// Liang-Barsky: clips the segment p-q to the rectangle; false if nothing is left.
bool clip_segment(PixelPoint& p, PixelPoint& q, double x0, double y0, double x1, double y1) {
  double t0 = 0.0, t1 = 1.0;
  const double dx = q.x - p.x, dy = q.y - p.y;
  const double ps[4] = {-dx, dx, -dy, dy};
  const double qs[4] = {p.x - x0, x1 - p.x, p.y - y0, y1 - p.y};
  for (int k = 0; k < 4; ++k) {
    if (ps[k] == 0.0) {
      if (qs[k] < 0.0) return false;
    } else {
      const double t = qs[k] / ps[k];
      if (ps[k] < 0.0) {
        if (t > t1) return false;
        t0 = std::max(t0, t);
      } else {
        if (t < t0) return false;
        t1 = std::min(t1, t);
      }
    }
  }
  const PixelPoint a{p.x + t0 * dx, p.y + t0 * dy}, b{p.x + t1 * dx, p.y + t1 * dy};
  p = a;
  q = b;
  return true;
}

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

struct AxesPlan {
  AxesLayout layout;
  const Axes* axes = nullptr;
  bool show_xlabel = true;
  double top_deco = 0.0, bottom_deco = 0.0;
};

struct Plan {
  std::vector<AxesPlan> axes;
  double title_height = 0.0;
};

Plan make_plan(const FigureOptions& o, const std::vector<std::unique_ptr<Axes>>& all, cairo_t* cr) {
  Plan plan;
  const double W = o.width, H = o.height;
  plan.title_height = o.title.empty() ? 0.0 : font_fig_title + 12.0;
  const std::size_t n = all.size();
  if (n == 0) return plan;

  // Shared x range: the first explicit limits, else the union of the data.
  std::optional<std::pair<double, double>> shared_x;
  if (o.share_x) {
    const Scale xs = AxesAccess::xscale(*all.front());
    for (std::size_t i = 1; i < n; ++i) {
      if (AxesAccess::xscale(*all[i]) != xs) {
        throw std::invalid_argument("twin::plot::Figure: share_x needs one x scale, but axes " +
                                    std::to_string(i) + " differs from axes 0 (linear against log10)");
      }
    }
    for (const auto& a : all) {
      if (AxesAccess::xlim(*a)) {
        shared_x = *AxesAccess::xlim(*a);
        break;
      }
    }
    if (!shared_x) {
      Range u;
      for (const auto& a : all) {
        const Range r = data_range(*a, true, xs);
        if (!r.empty()) {
          u.add(r.lo);
          u.add(r.hi);
        }
      }
      shared_x = finish_range(u, xs);
    }
  }

  const int y_target = std::clamp(static_cast<int>(std::lround(H / (static_cast<double>(n) * 50.0))), 3, 7);
  const int x_target = std::clamp(static_cast<int>(std::lround(W / 130.0)), 3, 9);
  double left = 0.0;
  set_font(cr, font_tick);
  const double tick_text_h = measure(cr, "0123456789").height;
  for (std::size_t i = 0; i < n; ++i) {
    const Axes& a = *all[i];
    AxesPlan p;
    p.axes = &a;
    AxesLayout& L = p.layout;
    L.x_scale = o.share_x ? AxesAccess::xscale(*all.front()) : AxesAccess::xscale(a);
    L.y_scale = AxesAccess::yscale(a);
    std::pair<double, double> xr = shared_x ? *shared_x
                                  : AxesAccess::xlim(a) ? *AxesAccess::xlim(a)
                                                        : finish_range(data_range(a, true, L.x_scale), L.x_scale);
    std::pair<double, double> yr = AxesAccess::ylim(a) ? *AxesAccess::ylim(a)
                                                       : finish_range(data_range(a, false, L.y_scale), L.y_scale);
    for (auto [r, s, name] : {std::tuple{xr, L.x_scale, "x"}, std::tuple{yr, L.y_scale, "y"}}) {
      if (s == Scale::log10 && !(r.first > 0.0)) {
        throw std::invalid_argument(std::string("twin::plot::Figure: axes ") + std::to_string(i) +
                                    " has a log10 " + name + " axis with limits <= 0");
      }
    }
    L.x_lo = xr.first;
    L.x_hi = xr.second;
    L.y_lo = yr.first;
    L.y_hi = yr.second;
    L.x_ticks = make_ticks(L.x_lo, L.x_hi, L.x_scale, x_target);
    L.y_ticks = make_ticks(L.y_lo, L.y_hi, L.y_scale, y_target);
    L.x_tick_labels = !o.share_x || i + 1 == n;
    p.show_xlabel = L.x_tick_labels && !AxesAccess::xlabel(a).empty();
    double wmax = 0.0;
    for (const auto& s : L.y_ticks.labels) wmax = std::max(wmax, measure(cr, s).width);
    left = std::max(left, wmax + tick_len + tick_gap + (AxesAccess::ylabel(a).empty() ? 0.0 : font_label + 10.0));
    p.top_deco = AxesAccess::title(a).empty() ? 8.0 : font_title + 12.0;
    p.bottom_deco = (L.x_tick_labels ? tick_len + tick_gap + tick_text_h + 4.0 : 4.0) +
                    (p.show_xlabel ? font_label + 10.0 : 0.0) + 6.0;
    plan.axes.push_back(std::move(p));
  }
  left += pad;
  const double right = pad + 14.0;
  double deco = 0.0;
  for (const auto& p : plan.axes) deco += p.top_deco + p.bottom_deco;
  const double plot_h = std::max(10.0, (H - 2.0 * pad - plan.title_height - deco) / static_cast<double>(n));
  double y = pad + plan.title_height;
  for (auto& p : plan.axes) {
    y += p.top_deco;
    p.layout.left = left;
    p.layout.width = std::max(10.0, W - left - right);
    p.layout.top = y;
    p.layout.height = plot_h;
    y += plot_h + p.bottom_deco;
  }
  return plan;
}

// The series' points in pixels, non-usable points as NaN.
std::vector<PixelPoint> to_pixels(const AxesLayout& L, std::span<const double> x, std::span<const double> y) {
  std::vector<PixelPoint> pts(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (usable(x[i], L.x_scale) && usable(y[i], L.y_scale)) {
      pts[i] = {L.x_to_px(x[i]), L.y_to_px(y[i])};
    } else {
      pts[i] = {nan_v, nan_v};
    }
  }
  return pts;
}

bool finite(const PixelPoint& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

void draw_line_series(cairo_t* cr, const AxesLayout& L, const Series& s) {
  std::vector<PixelPoint> pts = to_pixels(L, s.x, s.y);
  if (pts.size() > 2 * static_cast<std::size_t>(L.width)) pts = decimate_columns(pts);
  // Clip to the plot area grown by a margin (so thick lines and markers at the edge show).
  const double m = 10.0 + s.line.width + s.line.marker_size;
  const double x0 = L.left - m, y0 = L.top - m, x1 = L.left + L.width + m, y1 = L.top + L.height + m;
  set_color(cr, s.color);
  cairo_set_line_width(cr, s.line.width);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  if (s.line.style != LineStyle::none) {
    set_dash(cr, s.line.style, s.line.width);
    cairo_new_path(cr);
    bool open = false;
    PixelPoint last{nan_v, nan_v};
    for (std::size_t i = 1; i < pts.size(); ++i) {
      PixelPoint p = pts[i - 1], q = pts[i];
      if (!finite(p) || !finite(q) || !clip_segment(p, q, x0, y0, x1, y1)) {
        open = false;
        continue;
      }
      if (!open || p.x != last.x || p.y != last.y) cairo_move_to(cr, p.x, p.y);
      cairo_line_to(cr, q.x, q.y);
      last = q;
      open = true;
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0.0);
  }
  if (s.line.marker != Marker::none) {
    cairo_set_line_width(cr, std::max(1.0, s.line.width));
    for (const auto& p : pts) {
      if (finite(p) && p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1) {
        draw_marker(cr, s.line.marker, p.x, p.y, s.line.marker_size);
      }
    }
  }
}

void draw_band(cairo_t* cr, const AxesLayout& L, const Series& s) {
  const std::vector<PixelPoint> lo = to_pixels(L, s.x, s.y), hi = to_pixels(L, s.x, s.y2);
  const bool decimate = lo.size() > 2 * static_cast<std::size_t>(L.width);
  auto clamp_px = [](double v) { return std::clamp(v, -1e6, 1e6); };
  set_color(cr, s.color, s.band.opacity);
  cairo_new_path(cr);
  std::vector<PixelPoint> upper, lower;
  auto flush = [&] {
    if (upper.size() >= 2) {
      cairo_move_to(cr, upper.front().x, upper.front().y);
      for (std::size_t k = 1; k < upper.size(); ++k) cairo_line_to(cr, upper[k].x, upper[k].y);
      for (std::size_t k = lower.size(); k-- > 0;) cairo_line_to(cr, lower[k].x, lower[k].y);
      cairo_close_path(cr);
    }
    upper.clear();
    lower.clear();
  };
  std::size_t i = 0;
  while (i < lo.size()) {
    if (!finite(lo[i]) || !finite(hi[i])) {
      flush();
      ++i;
      continue;
    }
    if (!decimate) {
      upper.push_back({clamp_px(hi[i].x), clamp_px(hi[i].y)});
      lower.push_back({clamp_px(lo[i].x), clamp_px(lo[i].y)});
      ++i;
      continue;
    }
    // One pixel column: the band's envelope (smallest row of the upper edge, largest row
    // of the lower edge; rows grow downwards) at its first and last x.
    const double column = std::floor(lo[i].x);
    const double xa = lo[i].x;
    double xb = xa, top = hi[i].y, bottom = lo[i].y;
    std::size_t j = i;
    while (j < lo.size() && finite(lo[j]) && finite(hi[j]) && std::floor(lo[j].x) == column) {
      xb = lo[j].x;
      top = std::min({top, hi[j].y, lo[j].y});
      bottom = std::max({bottom, lo[j].y, hi[j].y});
      ++j;
    }
    upper.push_back({clamp_px(xa), clamp_px(top)});
    upper.push_back({clamp_px(xb), clamp_px(top)});
    lower.push_back({clamp_px(xa), clamp_px(bottom)});
    lower.push_back({clamp_px(xb), clamp_px(bottom)});
    i = j;
  }
  flush();
  cairo_fill(cr);
}

void draw_reference(cairo_t* cr, const AxesLayout& L, const Series& s) {
  set_color(cr, s.color);
  cairo_set_line_width(cr, s.line.width);
  set_dash(cr, s.line.style == LineStyle::none ? LineStyle::solid : s.line.style, s.line.width);
  if (s.kind == Kind::hline && usable(s.value, L.y_scale)) {
    const double y = L.y_to_px(s.value);
    cairo_move_to(cr, L.left, y);
    cairo_line_to(cr, L.left + L.width, y);
  } else if (s.kind == Kind::vline && usable(s.value, L.x_scale)) {
    const double x = L.x_to_px(s.value);
    cairo_move_to(cr, x, L.top);
    cairo_line_to(cr, x, L.top + L.height);
  }
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0.0);
}

void draw_legend(cairo_t* cr, const AxesLayout& L, const Axes& a) {
  const LegendLocation where = AxesAccess::legend(a);
  if (where == LegendLocation::hidden) return;
  std::vector<const Series*> entries;
  for (const auto& s : AxesAccess::series(a)) {
    const std::string& label = s->kind == Kind::band ? s->band.label : s->line.label;
    if (!label.empty()) entries.push_back(s.get());
  }
  if (entries.empty()) return;
  set_font(cr, font_legend);
  const double row = font_legend + 7.0, sample = 28.0;
  double wmax = 0.0;
  for (const auto* s : entries) wmax = std::max(wmax, measure(cr, s->kind == Kind::band ? s->band.label : s->line.label).width);
  const double bw = 8.0 + sample + 6.0 + wmax + 8.0, bh = 6.0 + row * static_cast<double>(entries.size()) + 2.0;
  auto box_at = [&](LegendLocation w) {
    const bool right = w == LegendLocation::upper_right || w == LegendLocation::lower_right;
    const bool upper = w == LegendLocation::upper_right || w == LegendLocation::upper_left;
    return std::pair{right ? L.left + L.width - bw - 8.0 : L.left + 8.0,
                     upper ? L.top + 8.0 : L.top + L.height - bh - 8.0};
  };
  LegendLocation chosen = where;
  if (where == LegendLocation::best) {
    // The corner that hides the fewest data points (up to ~4000 sampled per series);
    // ties go to the order upper right, upper left, lower left, lower right.
    std::size_t fewest = std::numeric_limits<std::size_t>::max();
    for (LegendLocation w : {LegendLocation::upper_right, LegendLocation::upper_left,
                             LegendLocation::lower_left, LegendLocation::lower_right}) {
      const auto [bx, by] = box_at(w);
      std::size_t hidden = 0;
      for (const auto& s : AxesAccess::series(a)) {
        if (s->kind != Kind::line && s->kind != Kind::band) continue;
        const std::size_t stride = std::max<std::size_t>(1, s->x.size() / 4000);
        for (std::size_t i = 0; i < s->x.size(); i += stride) {
          for (const double yv : {s->y[i], s->kind == Kind::band ? s->y2[i] : s->y[i]}) {
            if (!usable(s->x[i], L.x_scale) || !usable(yv, L.y_scale)) continue;
            const double px = L.x_to_px(s->x[i]), py = L.y_to_px(yv);
            if (px >= bx && px <= bx + bw && py >= by && py <= by + bh) ++hidden;
          }
        }
      }
      if (hidden < fewest) {
        fewest = hidden;
        chosen = w;
      }
    }
  }
  const auto [bx, by] = box_at(chosen);
  cairo_rectangle(cr, bx, by, bw, bh);
  cairo_set_source_rgba(cr, 1.0, 1.0, 1.0, 0.85);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.7, 0.7, 0.7);
  cairo_set_line_width(cr, 1.0);
  cairo_stroke(cr);
  double y = by + 6.0 + row / 2.0;
  for (const auto* s : entries) {
    const double sx = bx + 8.0;
    if (s->kind == Kind::band) {
      set_color(cr, s->color, s->band.opacity);
      cairo_rectangle(cr, sx, y - 5.0, sample, 10.0);
      cairo_fill(cr);
    } else {
      set_color(cr, s->color);
      if (s->line.style != LineStyle::none || s->line.marker == Marker::none) {
        cairo_set_line_width(cr, s->line.width);
        set_dash(cr, s->line.style == LineStyle::none ? LineStyle::solid : s->line.style, s->line.width);
        cairo_move_to(cr, sx, y);
        cairo_line_to(cr, sx + sample, y);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0.0);
      }
      if (s->line.marker != Marker::none) draw_marker(cr, s->line.marker, sx + sample / 2.0, y, s->line.marker_size);
    }
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    draw_text(cr, s->kind == Kind::band ? s->band.label : s->line.label, sx + sample + 6.0, y, 0.0, 0.5);
    y += row;
  }
}

void draw_axes(cairo_t* cr, const AxesPlan& p) {
  const AxesLayout& L = p.layout;
  const Axes& a = *p.axes;
  const double x0 = L.left, y0 = L.top, x1 = L.left + L.width, y1 = L.top + L.height;
  auto inside_x = [&](double v) { const double px = L.x_to_px(v); return px >= x0 - 0.5 && px <= x1 + 0.5; };
  auto inside_y = [&](double v) { const double py = L.y_to_px(v); return py >= y0 - 0.5 && py <= y1 + 0.5; };

  // Grid (crisp: on pixel centres).
  if (AxesAccess::grid(a)) {
    cairo_set_line_width(cr, 1.0);
    for (int pass = 0; pass < 2; ++pass) {
      const bool minor = pass == 0;
      if (minor) cairo_set_source_rgb(cr, 0.93, 0.93, 0.93); else cairo_set_source_rgb(cr, 0.84, 0.84, 0.84);
      for (double v : minor ? L.x_ticks.minor : L.x_ticks.major) {
        if (!inside_x(v)) continue;
        const double px = std::floor(L.x_to_px(v)) + 0.5;
        cairo_move_to(cr, px, y0);
        cairo_line_to(cr, px, y1);
      }
      for (double v : minor ? L.y_ticks.minor : L.y_ticks.major) {
        if (!inside_y(v)) continue;
        const double py = std::floor(L.y_to_px(v)) + 0.5;
        cairo_move_to(cr, x0, py);
        cairo_line_to(cr, x1, py);
      }
      cairo_stroke(cr);
    }
  }

  // Data, clipped to the plot area: bands under lines under reference lines.
  cairo_save(cr);
  cairo_rectangle(cr, x0, y0, L.width, L.height);
  cairo_clip(cr);
  for (const auto& s : AxesAccess::series(a)) if (s->kind == Kind::band) draw_band(cr, L, *s);
  for (const auto& s : AxesAccess::series(a)) if (s->kind == Kind::line) draw_line_series(cr, L, *s);
  for (const auto& s : AxesAccess::series(a)) {
    if (s->kind == Kind::hline || s->kind == Kind::vline) draw_reference(cr, L, *s);
  }
  cairo_restore(cr);

  // Frame and ticks.
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, std::floor(x0) + 0.5, std::floor(y0) + 0.5, std::round(L.width), std::round(L.height));
  cairo_stroke(cr);
  for (int pass = 0; pass < 2; ++pass) {
    const double len = pass == 0 ? tick_len : minor_len;
    for (double v : pass == 0 ? L.x_ticks.major : L.x_ticks.minor) {
      if (!inside_x(v)) continue;
      const double px = std::floor(L.x_to_px(v)) + 0.5;
      cairo_move_to(cr, px, y1);
      cairo_line_to(cr, px, y1 + len);
    }
    for (double v : pass == 0 ? L.y_ticks.major : L.y_ticks.minor) {
      if (!inside_y(v)) continue;
      const double py = std::floor(L.y_to_px(v)) + 0.5;
      cairo_move_to(cr, x0, py);
      cairo_line_to(cr, x0 - len, py);
    }
  }
  cairo_stroke(cr);

  set_font(cr, font_tick);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  double label_bottom = y1 + tick_len + tick_gap;
  if (L.x_tick_labels) {
    double right_end = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < L.x_ticks.major.size(); ++k) {
      const double v = L.x_ticks.major[k];
      if (!inside_x(v)) continue;
      const double px = L.x_to_px(v);
      const double w = measure(cr, L.x_ticks.labels[k]).width;
      if (px - w / 2.0 < right_end + 6.0) continue;  // would overlap its left neighbour
      draw_text(cr, L.x_ticks.labels[k], px, y1 + tick_len + tick_gap, 0.5, 0.0);
      right_end = px + w / 2.0;
    }
    label_bottom += measure(cr, "0123456789").height;
  }
  double text_left = x0;
  for (std::size_t k = 0; k < L.y_ticks.major.size(); ++k) {
    const double v = L.y_ticks.major[k];
    if (!inside_y(v)) continue;
    const double w = measure(cr, L.y_ticks.labels[k]).width;
    draw_text(cr, L.y_ticks.labels[k], x0 - tick_len - tick_gap, L.y_to_px(v), 1.0, 0.5);
    text_left = std::min(text_left, x0 - tick_len - tick_gap - w);
  }

  set_font(cr, font_label);
  if (p.show_xlabel) draw_text(cr, AxesAccess::xlabel(a), (x0 + x1) / 2.0, label_bottom + 8.0, 0.5, 0.0);
  if (!AxesAccess::ylabel(a).empty()) {
    cairo_save(cr);
    cairo_translate(cr, text_left - 8.0, (y0 + y1) / 2.0);
    cairo_rotate(cr, -std::numbers::pi / 2.0);
    draw_text(cr, AxesAccess::ylabel(a), 0.0, 0.0, 0.5, 1.0);
    cairo_restore(cr);
  }
  if (!AxesAccess::title(a).empty()) {
    set_font(cr, font_title, true);
    draw_text(cr, AxesAccess::title(a), (x0 + x1) / 2.0, y0 - 8.0, 0.5, 1.0);
  }
  draw_legend(cr, L, a);
}

void render(cairo_t* cr, const FigureOptions& o, const Plan& plan) {
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_paint(cr);
  if (!o.title.empty()) {
    set_font(cr, font_fig_title, true);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    draw_text(cr, o.title, o.width / 2.0, pad, 0.5, 0.0);
  }
  for (const auto& p : plan.axes) draw_axes(cr, p);
}

std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// A scratch context for text measurement in layout().
struct Scratch {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1);
  cairo_t* cr = cairo_create(surface);
  ~Scratch() {
    cairo_destroy(cr);
    cairo_surface_destroy(surface);
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------
// AxesLayout.

double AxesLayout::x_to_px(double x) const {
  const double a = axis_t(x_lo, x_scale), b = axis_t(x_hi, x_scale);
  return left + (axis_t(x, x_scale) - a) / (b - a) * width;
}

double AxesLayout::y_to_px(double y) const {
  const double a = axis_t(y_lo, y_scale), b = axis_t(y_hi, y_scale);
  return top + height - (axis_t(y, y_scale) - a) / (b - a) * height;
}

// ---------------------------------------------------------------------------------------
// Axes.

Axes::Axes() = default;

Color Axes::next_color() {
  const auto& c = default_colors();
  return c[color_index_++ % c.size()];
}

Axes& Axes::line(std::span<const double> x, std::span<const double> y, const LineOptions& options) {
  check_lengths(x.size(), y.size(), "line", options.label);
  auto s = std::make_shared<Series>();
  s->kind = Kind::line;
  s->x.assign(x.begin(), x.end());
  s->y.assign(y.begin(), y.end());
  s->line = options;
  s->color = options.color ? *options.color : next_color();
  series_.push_back(std::move(s));
  return *this;
}

Axes& Axes::band(std::span<const double> x, std::span<const double> lower, std::span<const double> upper,
                 const BandOptions& options) {
  check_lengths(x.size(), lower.size(), "band (lower)", options.label);
  check_lengths(x.size(), upper.size(), "band (upper)", options.label);
  auto s = std::make_shared<Series>();
  s->kind = Kind::band;
  s->x.assign(x.begin(), x.end());
  s->y.assign(lower.begin(), lower.end());
  s->y2.assign(upper.begin(), upper.end());
  s->band = options;
  s->color = options.color ? *options.color : next_color();
  series_.push_back(std::move(s));
  return *this;
}

Axes& Axes::hline(double y, const LineOptions& options) {
  auto s = std::make_shared<Series>();
  s->kind = Kind::hline;
  s->value = y;
  s->line = options;
  s->color = options.color ? *options.color : Color{0.3, 0.3, 0.3, 1.0};
  series_.push_back(std::move(s));
  return *this;
}

Axes& Axes::vline(double x, const LineOptions& options) {
  auto s = std::make_shared<Series>();
  s->kind = Kind::vline;
  s->value = x;
  s->line = options;
  s->color = options.color ? *options.color : Color{0.3, 0.3, 0.3, 1.0};
  series_.push_back(std::move(s));
  return *this;
}

Axes& Axes::set_title(std::string title) { title_ = std::move(title); return *this; }
Axes& Axes::set_xlabel(std::string label) { xlabel_ = std::move(label); return *this; }
Axes& Axes::set_ylabel(std::string label) { ylabel_ = std::move(label); return *this; }
Axes& Axes::set_xscale(Scale s) { xscale_ = s; return *this; }
Axes& Axes::set_yscale(Scale s) { yscale_ = s; return *this; }
Axes& Axes::set_xlim(double lo, double hi) { check_limits(lo, hi, "set_xlim"); xlim_ = {lo, hi}; return *this; }
Axes& Axes::set_ylim(double lo, double hi) { check_limits(lo, hi, "set_ylim"); ylim_ = {lo, hi}; return *this; }
Axes& Axes::set_grid(bool on) { grid_ = on; return *this; }
Axes& Axes::set_legend(LegendLocation where) { legend_ = where; return *this; }

// ---------------------------------------------------------------------------------------
// Figure.

Figure::Figure(FigureOptions options) : options_(std::move(options)) {
  if (options_.width <= 0 || options_.height <= 0 || !(options_.dpi > 0.0)) {
    throw std::invalid_argument("twin::plot::Figure: width, height and dpi must be > 0");
  }
}

Axes& Figure::add_axes() {
  axes_.push_back(std::unique_ptr<Axes>(new Axes()));
  return *axes_.back();
}

Axes& Figure::axes(std::size_t i) {
  if (i >= axes_.size()) {
    throw std::out_of_range("twin::plot::Figure::axes: index " + std::to_string(i) + " of " +
                            std::to_string(axes_.size()));
  }
  return *axes_[i];
}

Figure& Figure::set_title(std::string title) {
  options_.title = std::move(title);
  return *this;
}

std::vector<AxesLayout> Figure::layout() const {
  Scratch s;
  const Plan plan = make_plan(options_, axes_, s.cr);
  std::vector<AxesLayout> out;
  for (const auto& p : plan.axes) out.push_back(p.layout);
  return out;
}

void Figure::save(const std::filesystem::path& path) const {
  const std::string ext = lower_extension(path);
  if (ext != ".png" && ext != ".svg") {
    throw std::invalid_argument("twin::plot::Figure::save: cannot write '" + path.string() + "': extension '" +
                                ext + "' is not supported; use .png or .svg");
  }
  // Layout first (it may throw on bad limits) so no file is left half written.
  Scratch scratch;
  const Plan plan = make_plan(options_, axes_, scratch.cr);
  cairo_surface_t* surface = nullptr;
  if (ext == ".png") {
    surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options_.width, options_.height);
  } else {
    const double pt = 72.0 / options_.dpi;
    surface = cairo_svg_surface_create(path.c_str(), options_.width * pt, options_.height * pt);
  }
  cairo_t* cr = cairo_create(surface);
  if (ext == ".svg") cairo_scale(cr, 72.0 / options_.dpi, 72.0 / options_.dpi);
  render(cr, options_, plan);
  cairo_status_t status = cairo_status(cr);
  cairo_destroy(cr);
  if (status == CAIRO_STATUS_SUCCESS) {
    if (ext == ".png") {
      status = cairo_surface_write_to_png(surface, path.c_str());
    } else {
      cairo_surface_finish(surface);
      status = cairo_surface_status(surface);
    }
  }
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("twin::plot::Figure::save: cannot write '" + path.string() +
                             "': " + cairo_status_to_string(status));
  }
}

}  // namespace twin::plot
