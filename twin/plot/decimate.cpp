#include "twin/plot/decimate.hpp"

#include <algorithm>
#include <cmath>

namespace twin::plot {

std::vector<PixelPoint> decimate_columns(std::span<const PixelPoint> points) {
  std::vector<PixelPoint> out;
  out.reserve(std::min<std::size_t>(points.size(), 4096));
  std::size_t i = 0;
  const std::size_t n = points.size();
  while (i < n) {
    const PixelPoint& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      out.push_back(p);
      ++i;
      continue;
    }
    const double column = std::floor(p.x);
    std::size_t first = i, imin = i, imax = i, last = i;
    ++i;
    while (i < n && std::isfinite(points[i].x) && std::isfinite(points[i].y) &&
           std::floor(points[i].x) == column) {
      if (points[i].y < points[imin].y) imin = i;
      if (points[i].y > points[imax].y) imax = i;
      last = i;
      ++i;
    }
    // Emit first, min, max, last in index order, each once.
    std::size_t idx[4] = {first, imin < imax ? imin : imax, imin < imax ? imax : imin, last};
    std::size_t prev = static_cast<std::size_t>(-1);
    for (std::size_t k : idx) {
      if (k != prev) out.push_back(points[k]);
      prev = k;
    }
  }
  return out;
}

}  // namespace twin::plot
