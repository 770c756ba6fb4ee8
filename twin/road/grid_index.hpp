#pragma once
// A uniform 2-D bin grid over x-y (internal to twin/road): items (triangles, reference
// line segments) are binned by their x-y bounding boxes into square cells, stored as
// compressed rows (cell_start_, items_), so a query reads one contiguous run of indices
// and allocates nothing.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace twin::road::detail {

class GridIndex {
 public:
  GridIndex() = default;

  // boxes: (x_min, y_min, x_max, y_max) per item. cell: cell edge, m (> 0).
  void build(const std::vector<Eigen::Vector4d>& boxes, double cell) {
    x0_ = y0_ = std::numeric_limits<double>::infinity();
    double x1 = -x0_, y1 = -y0_;
    for (const auto& b : boxes) {
      x0_ = std::min(x0_, b[0]);
      y0_ = std::min(y0_, b[1]);
      x1 = std::max(x1, b[2]);
      y1 = std::max(y1, b[3]);
    }
    if (boxes.empty()) x0_ = y0_ = x1 = y1 = 0.0;
    inv_ = 1.0 / cell;
    nx_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor((x1 - x0_) * inv_)) + 1);
    ny_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor((y1 - y0_) * inv_)) + 1);
    cell_start_.assign(static_cast<std::size_t>(nx_ * ny_ + 1), 0);
    auto range = [&](const Eigen::Vector4d& b, std::int64_t& i0, std::int64_t& i1, std::int64_t& j0,
                     std::int64_t& j1) {
      i0 = clamp_x(b[0]), i1 = clamp_x(b[2]), j0 = clamp_y(b[1]), j1 = clamp_y(b[3]);
    };
    for (const auto& b : boxes) {
      std::int64_t i0, i1, j0, j1;
      range(b, i0, i1, j0, j1);
      for (auto j = j0; j <= j1; ++j)
        for (auto i = i0; i <= i1; ++i) ++cell_start_[static_cast<std::size_t>(j * nx_ + i + 1)];
    }
    for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
    items_.resize(cell_start_.back());
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      std::int64_t i0, i1, j0, j1;
      range(boxes[k], i0, i1, j0, j1);
      for (auto j = j0; j <= j1; ++j)
        for (auto i = i0; i <= i1; ++i)
          items_[fill[static_cast<std::size_t>(j * nx_ + i)]++] = static_cast<std::uint32_t>(k);
    }
  }

  // Items whose boxes overlap the cell holding (x, y); empty outside the grid.
  std::span<const std::uint32_t> at(double x, double y) const {
    const double fx = (x - x0_) * inv_, fy = (y - y0_) * inv_;
    if (!(fx >= 0.0 && fy >= 0.0)) return {};
    const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
    if (i >= nx_ || j >= ny_) return {};
    return cell(i, j);
  }
  std::span<const std::uint32_t> cell(std::int64_t i, std::int64_t j) const {
    const auto c = static_cast<std::size_t>(j * nx_ + i);
    return {items_.data() + cell_start_[c], items_.data() + cell_start_[c + 1]};
  }
  std::int64_t clamp_x(double x) const {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((x - x0_) * inv_)), 0, nx_ - 1);
  }
  std::int64_t clamp_y(double y) const {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((y - y0_) * inv_)), 0, ny_ - 1);
  }
  std::int64_t nx() const { return nx_; }
  std::int64_t ny() const { return ny_; }
  std::size_t entries() const { return items_.size(); }

 private:
  double x0_ = 0.0, y0_ = 0.0, inv_ = 1.0;
  std::int64_t nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> cell_start_{0, 0};
  std::vector<std::uint32_t> items_;
};

}  // namespace twin::road::detail
