#pragma once
// OpenCRG road files (ASAM OpenCRG 1.x, the "crg-txt" IPLOS container).
//
// File: blocks opened by "$NAME" lines and closed by a "$" line (or the next block),
// "*" in column 1 starts a comment line and "!" an inline comment (header only), then a
// "$$$$..." separator line and the data. Read here:
//   $CT             comment text (kept in comment())
//   $ROAD_CRG       REFERENCE_LINE_START_U, REFERENCE_LINE_INCREMENT, LONG_SECTION_V_RIGHT,
//                   LONG_SECTION_V_INCREMENT, REFERENCE_LINE_START_X/Y/PHI/Z (keywords in
//                   any case; END_U/X/Y/PHI are read but the data decide: nu = rows)
//   $ROAD_CRG_MODS  GRID_NAN_MODE (0 keep NaN, 1 set to GRID_NAN_OFFSET, 2 keep last
//                   valid value of the cross section), GRID_NAN_OFFSET
//   $ROAD_CRG_OPTS, $ROAD_CRG_MPRO: parsed as key = value, not applied
//   $KD_Definition  "#:LRFI" | "#:LDFI" (text, 10 / 20 characters per value, 8 / 4 per
//                   80-character record, each row starting a new record) | "#:KRBI" |
//                   "#:KDBI" (binary big-endian float / double, rows filling 80-byte
//                   records successively, the last one padded with NaN);
//                   "U:reference line u,m,BEGIN,INCREMENT" (virtual channel: overrides the
//                   header), "D:" channels in column order: "reference line phi,rad",
//                   "reference line slope,m/m", "reference line banking,m/m", and long
//                   sections "long section at v = V,m" (by position) or "long section N,m"
//                   (by number: v = V_RIGHT + (N - 1) V_INCREMENT).
// A value whose field starts with "*" ("*missing*", "**unused**") is NaN.
//
// Geometry (u along the reference line, v to its left, both m; rows i = 0..nu-1 at
// u_i = u_begin + i du):
//   - reference line: P_0 = (START_X, START_Y), P_i = P_{i-1} + du (cos p_i, sin p_i), with
//     p_i the heading of interval i = the phi channel's row i (row 0 unused, as in OpenCRG)
//     or START_PHI everywhere without a phi channel: a polyline.
//   - (u, v) -> (x, y), "mitred" polyline: interval i maps v-offset lines to the segment
//     between the mitre points A = P_{i-1} + v m_{i-1} and B = P_i + v m_i, with m_k the
//     mitre vector of node k (m . N = 1 for both adjacent segment normals N), linearly in u.
//     The map is continuous; its inverse (x, y) -> (u, v) is exact: v is the distance to the
//     segment's line, u from the fraction between the two mitre lines (a bin grid of the
//     interval quads finds the interval). On a straight line it is the rigid transform.
//   - z(u, v) = bilinear(z grid)(u, v) + z_ref(u) + b(u) v, with z_ref(u_i) = START_Z +
//     du sum_{k<=i} s_k (slope s_k of interval k, row 0 unused), linear in each interval,
//     and b(u) the banking channel (one value per row) interpolated linearly.
//   - normal from the gradient: (dz/du, dz/dv) mapped to (dz/dx, dz/dy) with the exact
//     Jacobian of the (u, v) -> (x, y) map.
// No road (std::nullopt): u outside [u_begin, u_end], v outside [v_right, v_left], or a NaN
// corner of the grid cell (GRID_NAN_MODE 0, twin's default: OpenCRG's tools default to
// "keep last", which CrgOptions::nan_mode = 2 selects).
//
// Not supported: $ROAD_CRG_FILE references, the BORDER_MODE_* extrapolation beyond the
// grid, REFLINE_CONTINUATION, the SCALE_* / REFLINE_OFFSET_* / REFPOINT_* modifiers,
// map projections (MPRO), WGS84 coordinates, closing a reference line to its END_X/Y.
#include "twin/road/grid_index.hpp"
#include "twin/road/surface.hpp"

#include <map>
#include <string>
#include <vector>

namespace twin::road {

struct CrgOptions {
  int nan_mode = -1;  // -1: the file's GRID_NAN_MODE, else 0 (no road); 0, 1, 2 as above
  double nan_offset = 0.0;  // m, for nan_mode = 1 (the file's GRID_NAN_OFFSET when nan_mode = -1)
  double mu = 1.0;          // friction scale of the whole road
};

class CrgSurface final : public Surface {
 public:
  // Throws RoadError "path:line: message" on a file that does not parse (a bad number, a
  // missing block or channel, a row with the wrong number of values, truncated data).
  static CrgSurface load(const std::string& path, const CrgOptions& options = {});

  std::optional<SurfacePoint> query(double x, double y) const override;
  std::optional<double> height(double x, double y) const override;
  Bounds bounds() const override { return bounds_; }

  // Curved-grid coordinates of the world point (x, y), or std::nullopt off the grid.
  std::optional<Eigen::Vector2d> xy_to_uv(double x, double y) const;
  // World (x, y) of grid coordinates (u, v) (any u in [u_begin, u_end]).
  Eigen::Vector2d uv_to_xy(double u, double v) const;
  // Height at grid coordinates, or std::nullopt (off the grid, NaN cell).
  std::optional<double> height_uv(double u, double v) const;

  int nu() const { return nu_; }
  int nv() const { return static_cast<int>(v_.size()); }
  double u_begin() const { return u0_; }
  double u_end() const { return u0_ + du_ * (nu_ - 1); }
  double u_increment() const { return du_; }
  const std::vector<double>& v() const { return v_; }
  // Grid value (relative to the reference line) at row iu, column iv (NaN where missing).
  double z_grid(int iu, int iv) const { return z_[static_cast<std::size_t>(iu) * v_.size() + iv]; }
  const std::string& format() const { return format_; }
  const std::string& comment() const { return comment_; }
  // Number of grid values that are NaN (after the NaN mode was applied).
  std::size_t nan_count() const;
  // The $ROAD_CRG keywords as read (lower case).
  const std::map<std::string, double>& header() const { return header_; }

 private:
  CrgSurface() = default;
  struct Cell {
    int iu;
    double fu;  // fraction in the interval
    int iv;
    double fv;
  };
  bool locate(double u, double v, Cell& c) const;
  // Height and (dz/du, dz/dv) at (u, v); false on no road.
  bool eval(double u, double v, double& z, double& zu, double& zv) const;
  // (u, v) and interval of (x, y); false off the grid.
  bool invert(double x, double y, double& u, double& v, int& seg) const;

  std::string path_, format_, comment_;
  std::map<std::string, double> header_;
  int nu_ = 0;
  double u0_ = 0.0, du_ = 0.01;
  std::vector<double> v_;      // ascending, m
  bool v_uniform_ = false;
  std::vector<double> z_;      // nu x nv, row-major
  std::vector<double> zref_;   // nu, reference line height
  std::vector<double> slope_;  // nu (row 0 unused), interval slope
  std::vector<double> bank_;   // nu or empty
  std::vector<Eigen::Vector2d> nodes_, tangents_, normals_, mitres_;  // nodes/mitres: nu; tangents/normals: nu (row 0 unused)
  bool straight_ = true;
  detail::GridIndex index_;
  Bounds bounds_;
  double mu_ = 1.0;
};

}  // namespace twin::road
