#pragma once
// Decimation of a polyline in pixel space for drawing: consecutive points that fall in the
// same pixel column (floor of x) are replaced by the first, the minimum, the maximum and
// the last of them, in the order they occur (duplicates dropped). The drawn envelope is
// the same, and the output has at most 4 points per run of one column, so 10^6 samples
// over a 900 px plot draw a few thousand segments. Non-finite points pass through (they
// are the gaps of the line and split the groups).
#include <span>
#include <vector>

namespace twin::plot {

struct PixelPoint {
  double x = 0.0, y = 0.0;  // px
};

std::vector<PixelPoint> decimate_columns(std::span<const PixelPoint> points);

}  // namespace twin::plot
