// Figures: the files cairo writes (magic bytes, PNG size read back), a line landing on the
// pixel row the axis mapping gives, shared x, log axes, NaN gaps, constant and empty data,
// 10^6 points decimated with the envelope kept, refusals.
#include <cairo.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "twin/plot/decimate.hpp"
#include "twin/plot/figure.hpp"

namespace twin::plot {
namespace {

namespace fs = std::filesystem;
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

// A PNG read back through cairo, with its pixels as grey levels 0..255 (ARGB32 premultiplied,
// opaque here: the figure paints a white background).
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint32_t> argb;
  explicit Image(const fs::path& p) {
    cairo_surface_t* s = cairo_image_surface_create_from_png(p.c_str());
    EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << p;
    if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS) {
      cairo_surface_flush(s);
      width = cairo_image_surface_get_width(s);
      height = cairo_image_surface_get_height(s);
      const int stride = cairo_image_surface_get_stride(s);
      const unsigned char* data = cairo_image_surface_get_data(s);
      argb.resize(static_cast<std::size_t>(width) * height);
      for (int y = 0; y < height; ++y) {
        const auto* row = reinterpret_cast<const std::uint32_t*>(data + static_cast<std::ptrdiff_t>(y) * stride);
        for (int x = 0; x < width; ++x) argb[static_cast<std::size_t>(y) * width + x] = row[x];
      }
    }
    cairo_surface_destroy(s);
  }
  std::uint32_t at(int x, int y) const { return argb[static_cast<std::size_t>(y) * width + x]; }
  int red(int x, int y) const { return (at(x, y) >> 16) & 0xff; }
  int green(int x, int y) const { return (at(x, y) >> 8) & 0xff; }
  int blue(int x, int y) const { return at(x, y) & 0xff; }
  int grey(int x, int y) const { return (red(x, y) + green(x, y) + blue(x, y)) / 3; }
};

std::string head(const fs::path& p, std::size_t n) {
  const auto bytes = twin::test::read_bytes(p);
  return std::string(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(std::min(n, bytes.size())));
}

std::vector<double> linspace(double a, double b, std::size_t n) {
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = a + (b - a) * static_cast<double>(i) / static_cast<double>(n - 1);
  return v;
}

TEST(plot_figure, WritesPngAndSvgByExtension) {
  twin::test::TempDir dir;
  Figure fig({.title = "Yaw rate, J-turn"});
  const auto x = linspace(0.0, 10.0, 200);
  std::vector<double> y(x.size()), lo(x.size()), hi(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    y[i] = std::sin(x[i]);
    lo[i] = y[i] - 0.2;
    hi[i] = y[i] + 0.2;
  }
  fig.add_axes()
      .band(x, lo, hi, {.label = "measured, 95 % CI"})
      .line(x, y, {.label = "mean of runs"})
      .line(x, lo, {.label = "model", .style = LineStyle::dashed, .marker = Marker::circle})
      .set_xlabel("time [s]")
      .set_ylabel("yaw rate [rad/s]")
      .set_title("run statistics");
  fig.save(dir.path / "a.png");
  fig.save(dir.path / "b.SVG");
  EXPECT_EQ(head(dir.path / "a.png", 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const std::string svg = head(dir.path / "b.SVG", 400);
  EXPECT_NE(svg.find("<svg"), std::string::npos) << svg;
  // 10 x 6 in at 100 dpi: 720 x 432 pt.
  EXPECT_NE(svg.find("width=\"720"), std::string::npos) << svg;
  EXPECT_NE(svg.find("height=\"432"), std::string::npos) << svg;
  const Image img(dir.path / "a.png");
  EXPECT_EQ(img.width, 1000);
  EXPECT_EQ(img.height, 600);
}

TEST(plot_figure, PngHasTheRequestedSize) {
  twin::test::TempDir dir;
  Figure fig({.width = 640, .height = 480});
  fig.add_axes().line(std::vector<double>{0, 1}, std::vector<double>{0, 1});
  fig.save(dir.path / "s.png");
  const Image img(dir.path / "s.png");
  EXPECT_EQ(img.width, 640);
  EXPECT_EQ(img.height, 480);
}

TEST(plot_figure, HorizontalLineLandsOnTheMappedRow) {
  twin::test::TempDir dir;
  Figure fig;
  fig.add_axes()
      .line(std::vector<double>{0.0, 1.0}, std::vector<double>{0.3, 0.3},
            {.color = Color::rgb(0xff0000), .width = 2.0})
      .set_xlim(0.0, 1.0)
      .set_ylim(0.0, 1.0)
      .set_grid(false);
  const auto layout = fig.layout();
  ASSERT_EQ(layout.size(), 1u);
  const AxesLayout& L = layout[0];
  EXPECT_NEAR(L.y_to_px(0.0), L.top + L.height, 1e-12);
  EXPECT_NEAR(L.y_to_px(1.0), L.top, 1e-12);
  fig.save(dir.path / "h.png");
  const Image img(dir.path / "h.png");
  const double row = L.y_to_px(0.3);  // the line's centre; a 2 px line covers row-1..row+1
  for (double xd : {0.1, 0.5, 0.9}) {
    const int col = static_cast<int>(L.x_to_px(xd));
    // The reddest row in this column is the mapped one.
    int best = -1, best_score = -1;
    for (int y = static_cast<int>(L.top) + 2; y < static_cast<int>(L.top + L.height) - 2; ++y) {
      const int score = img.red(col, y) - img.green(col, y);
      if (score > best_score) {
        best_score = score;
        best = y;
      }
    }
    EXPECT_GT(best_score, 200) << "no red line in column " << col;
    EXPECT_NEAR(best + 0.5, row, 1.0) << "column " << col;
    // White a few rows away.
    EXPECT_GT(img.grey(col, static_cast<int>(row) + 6), 250);
    EXPECT_GT(img.grey(col, static_cast<int>(row) - 6), 250);
  }
}

TEST(plot_figure, StackedAxesShareX) {
  Figure fig({.share_x = true});
  fig.add_axes().line(std::vector<double>{0.0, 5.0}, std::vector<double>{1.0, 2.0}).set_xlabel("hidden");
  fig.add_axes().line(std::vector<double>{2.0, 20.0}, std::vector<double>{-1.0, 1.0}).set_xlabel("distance [m]");
  const auto L = fig.layout();
  ASSERT_EQ(L.size(), 2u);
  EXPECT_DOUBLE_EQ(L[0].x_lo, L[1].x_lo);
  EXPECT_DOUBLE_EQ(L[0].x_hi, L[1].x_hi);
  EXPECT_LT(L[0].x_lo, 0.0);   // union 0..20 with a 4 % margin
  EXPECT_GT(L[0].x_hi, 20.0);
  EXPECT_FALSE(L[0].x_tick_labels);
  EXPECT_TRUE(L[1].x_tick_labels);
  EXPECT_DOUBLE_EQ(L[0].left, L[1].left);
  EXPECT_LT(L[0].top + L[0].height, L[1].top);  // stacked, upper first
  EXPECT_DOUBLE_EQ(L[0].height, L[1].height);
  fig.axes(1).set_xscale(Scale::log10);
  EXPECT_THROW(fig.layout(), std::invalid_argument);
}

TEST(plot_figure, LogAxesForSpectra) {
  twin::test::TempDir dir;
  const auto f = linspace(0.0, 100.0, 1001);  // includes 0 Hz: a gap on the log axis
  std::vector<double> p(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) p[i] = 1e-3 / (1.0 + f[i] * f[i] / 25.0);
  Figure fig;
  auto& ax = fig.add_axes();
  ax.line(f, p, {.label = "PSD"}).set_xscale(Scale::log10).set_yscale(Scale::log10);
  ax.set_xlabel("frequency [Hz]").set_ylabel("PSD [(m/s^2)^2/Hz]");
  const auto L = fig.layout();
  EXPECT_GT(L[0].x_lo, 0.0);
  EXPECT_NEAR(std::log10(L[0].x_lo), -1.0 - 0.04 * 3.0, 1e-9);  // data 0.1 .. 100 Hz
  EXPECT_NEAR(L[0].x_to_px(1.0) - L[0].x_to_px(0.1), L[0].x_to_px(100.0) - L[0].x_to_px(10.0), 1e-9);
  EXPECT_EQ(L[0].x_ticks.labels, (std::vector<std::string>{"0.1", "1", "10", "100"}));
  EXPECT_FALSE(L[0].y_ticks.minor.empty());
  fig.save(dir.path / "psd.png");
  EXPECT_TRUE(fs::exists(dir.path / "psd.png"));
  Figure bad;
  bad.add_axes().set_yscale(Scale::log10).set_ylim(-1.0, 1.0);
  EXPECT_THROW(bad.save(dir.path / "bad.png"), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir.path / "bad.png"));
}

TEST(plot_figure, NaNLeavesAGap) {
  twin::test::TempDir dir;
  std::vector<double> x = linspace(0.0, 1.0, 101), y(101, 0.5);
  for (std::size_t i = 45; i <= 55; ++i) y[i] = nan_v;
  Figure fig;
  fig.add_axes().line(x, y, {.color = Color::rgb(0x0000ff), .width = 3.0}).set_xlim(0, 1).set_ylim(0, 1).set_grid(false);
  const auto L = fig.layout()[0];
  fig.save(dir.path / "gap.png");
  const Image img(dir.path / "gap.png");
  const int row = static_cast<int>(L.y_to_px(0.5));
  EXPECT_LT(img.red(static_cast<int>(L.x_to_px(0.2)), row), 80);   // blue line
  EXPECT_GT(img.red(static_cast<int>(L.x_to_px(0.5)), row), 250);  // the gap is white
  EXPECT_LT(img.red(static_cast<int>(L.x_to_px(0.8)), row), 80);
}

TEST(plot_figure, ConstantAndEmptyDataGetAUsableRange) {
  Figure fig;
  fig.add_axes().line(std::vector<double>{0.0, 1.0, 2.0}, std::vector<double>{4.0, 4.0, 4.0});
  fig.add_axes().line(std::vector<double>{}, std::vector<double>{});
  fig.add_axes().line(std::vector<double>{0.0, 1.0}, std::vector<double>{0.0, 0.0});
  const std::vector<double> all_nan{nan_v, nan_v};
  fig.add_axes().line(all_nan, all_nan);
  const auto L = fig.layout();
  EXPECT_NEAR(L[0].y_lo, 3.6, 1e-12);
  EXPECT_NEAR(L[0].y_hi, 4.4, 1e-12);
  EXPECT_EQ(L[1].y_lo, 0.0);
  EXPECT_EQ(L[1].y_hi, 1.0);
  EXPECT_EQ(L[2].y_lo, -1.0);
  EXPECT_EQ(L[2].y_hi, 1.0);
  EXPECT_EQ(L[3].x_lo, 0.0);
  for (const auto& l : L) EXPECT_GE(l.y_ticks.major.size(), 2u);
  twin::test::TempDir dir;
  EXPECT_NO_THROW(fig.save(dir.path / "degenerate.svg"));
}

TEST(plot_figure, MillionPointsKeepTheirEnvelope) {
  // 10^6 samples near zero with one spike: decimated to a few points per column, the
  // spike still reaches its row.
  const std::size_t n = 1'000'000;
  std::vector<double> x(n), y(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = static_cast<double>(i);
    y[i] = 0.01 * std::sin(static_cast<double>(i) * 0.001);
  }
  y[654'321] = 1.0;
  twin::test::TempDir dir;
  Figure fig;
  fig.add_axes().line(x, y, {.color = Color::rgb(0x000000), .width = 1.0}).set_ylim(-0.1, 1.1).set_grid(false);
  const auto L = fig.layout()[0];
  fig.save(dir.path / "million.png");
  const Image img(dir.path / "million.png");
  const int col = static_cast<int>(L.x_to_px(654'321.0));
  const int row_top = static_cast<int>(L.y_to_px(0.9));
  int darkest = 255;
  for (int dx = -1; dx <= 1; ++dx) darkest = std::min(darkest, img.grey(col + dx, row_top));
  EXPECT_LT(darkest, 160) << "the spike is missing at column " << col;
  // Away from the spike, row 0.9 is white.
  EXPECT_GT(img.grey(static_cast<int>(L.x_to_px(200'000.0)), row_top), 250);
}

TEST(plot_figure, DecimationKeepsFirstMinMaxLastPerColumn) {
  std::vector<PixelPoint> p;
  for (int i = 0; i < 100; ++i) p.push_back({10.0 + i * 0.009, static_cast<double>((i * 37 + 5) % 23)});
  p.push_back({nan_v, nan_v});
  p.push_back({11.5, 3.0});
  p.push_back({12.2, 4.0});
  const auto d = decimate_columns(p);
  ASSERT_EQ(d.size(), 4u + 1u + 2u);
  EXPECT_EQ(d.front().y, p.front().y);
  EXPECT_EQ(d[3].y, p[99].y);
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 4; ++i) {
    lo = std::min(lo, d[i].y);
    hi = std::max(hi, d[i].y);
  }
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 22.0);
  EXPECT_TRUE(std::isnan(d[4].x));
}

TEST(plot_figure, RefusesOtherExtensionsAndBadCalls) {
  twin::test::TempDir dir;
  Figure fig;
  fig.add_axes();
  try {
    fig.save(dir.path / "figure.jpg");
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(".jpg"), std::string::npos) << msg;
    EXPECT_NE(msg.find(".png or .svg"), std::string::npos) << msg;
  }
  EXPECT_FALSE(fs::exists(dir.path / "figure.jpg"));
  EXPECT_THROW(fig.save(dir.path / "noext"), std::invalid_argument);
  EXPECT_THROW(fig.save(dir.path / "missing" / "folder.png"), std::runtime_error);
  auto& ax = fig.axes(0);
  EXPECT_THROW(ax.line(std::vector<double>{1, 2}, std::vector<double>{1}), std::invalid_argument);
  EXPECT_THROW(ax.set_xlim(1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(fig.axes(3), std::out_of_range);
  EXPECT_THROW(Figure({.width = 0}), std::invalid_argument);
}

}  // namespace
}  // namespace twin::plot
