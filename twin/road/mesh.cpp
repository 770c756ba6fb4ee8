#include "twin/road/mesh.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace twin::road {

namespace {

[[noreturn]] void fail(const std::string& path, std::size_t line, const std::string& what) {
  throw RoadError{path + ":" + std::to_string(line) + ": " + what};
}

void add_polygon(TriangleMesh& m, const std::vector<std::uint32_t>& poly) {
  for (std::size_t k = 1; k + 1 < poly.size(); ++k) m.triangles.push_back({poly[0], poly[k], poly[k + 1]});
}

}  // namespace

TriangleMesh load_obj(const std::string& path) {
  std::ifstream in{path};
  if (!in) throw RoadError{path + ": cannot open"};
  TriangleMesh m;
  std::string line;
  std::size_t ln = 0;
  std::vector<std::uint32_t> poly;
  while (std::getline(in, line)) {
    ++ln;
    std::istringstream s{line};
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      Eigen::Vector3d v;
      if (!(s >> v.x() >> v.y() >> v.z())) fail(path, ln, "vertex needs 3 numbers");
      if (!v.allFinite()) fail(path, ln, "vertex is not finite");
      m.vertices.push_back(v);
    } else if (tag == "f") {
      poly.clear();
      std::string tok;
      while (s >> tok) {
        char* end = nullptr;
        const long i = std::strtol(tok.c_str(), &end, 10);
        if (end == tok.c_str() || (*end != '\0' && *end != '/')) fail(path, ln, "bad face index '" + tok + "'");
        const long n = static_cast<long>(m.vertices.size());
        const long idx = i > 0 ? i - 1 : n + i;  // negative: relative to the last vertex
        if (i == 0 || idx < 0 || idx >= n) fail(path, ln, "face index " + tok + " out of range");
        poly.push_back(static_cast<std::uint32_t>(idx));
      }
      if (poly.size() < 3) fail(path, ln, "face needs at least 3 vertices");
      add_polygon(m, poly);
    }
  }
  if (m.triangles.empty()) throw RoadError{path + ": no faces"};
  return m;
}

namespace {

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

bool ply_type(const std::string& s, PlyType& t) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::i8},    {"int8", PlyType::i8},      {"uchar", PlyType::u8},   {"uint8", PlyType::u8},
      {"short", PlyType::i16},  {"int16", PlyType::i16},    {"ushort", PlyType::u16}, {"uint16", PlyType::u16},
      {"int", PlyType::i32},    {"int32", PlyType::i32},    {"uint", PlyType::u32},   {"uint32", PlyType::u32},
      {"float", PlyType::f32},  {"float32", PlyType::f32},  {"double", PlyType::f64}, {"float64", PlyType::f64}};
  for (const auto& [n, v] : names)
    if (s == n) return t = v, true;
  return false;
}

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    case PlyType::f64: return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::f32;
  bool list = false;
  PlyType count_type = PlyType::u8;
};
struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> props;
};

class PlyReader {
 public:
  PlyReader(std::istream& in, int format, std::string path) : in_{in}, format_{format}, path_{std::move(path)} {}
  double read(PlyType t) {
    if (format_ == 0) {
      double v;
      if (!(in_ >> v)) throw RoadError{path_ + ": ascii data ends early or has a bad number"};
      return v;
    }
    unsigned char b[8];
    const std::size_t n = ply_size(t);
    if (!in_.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n)))
      throw RoadError{path_ + ": binary data ends early"};
    const bool little = format_ == 1;
    if (little != (std::endian::native == std::endian::little))
      for (std::size_t k = 0; k < n / 2; ++k) std::swap(b[k], b[n - 1 - k]);
    switch (t) {
      case PlyType::i8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
      case PlyType::u8: return b[0];
      case PlyType::i16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::u16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::i32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::u32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::f32: { float v; std::memcpy(&v, b, 4); return v; }
      case PlyType::f64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0.0;
  }

 private:
  std::istream& in_;
  int format_;  // 0 ascii, 1 binary little endian, 2 binary big endian
  std::string path_;
};

}  // namespace

TriangleMesh load_ply(const std::string& path) {
  std::ifstream in{path, std::ios::binary};
  if (!in) throw RoadError{path + ": cannot open"};
  std::string line;
  std::size_t ln = 0;
  auto next = [&]() {
    if (!std::getline(in, line)) fail(path, ln, "header ends before end_header");
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
  };
  next();
  if (line != "ply") fail(path, ln, "not a PLY file (first line must be 'ply')");
  int format = -1;
  std::vector<PlyElement> elems;
  for (;;) {
    next();
    std::istringstream s{line};
    std::string tag;
    s >> tag;
    if (tag == "end_header") break;
    if (tag == "comment" || tag == "obj_info" || tag.empty()) continue;
    if (tag == "format") {
      std::string f;
      s >> f;
      format = f == "ascii" ? 0 : f == "binary_little_endian" ? 1 : f == "binary_big_endian" ? 2 : -1;
      if (format < 0) fail(path, ln, "unknown format '" + f + "'");
    } else if (tag == "element") {
      PlyElement e;
      if (!(s >> e.name >> e.count)) fail(path, ln, "element needs a name and a count");
      elems.push_back(e);
    } else if (tag == "property") {
      if (elems.empty()) fail(path, ln, "property before any element");
      PlyProperty p;
      std::string t;
      s >> t;
      if (t == "list") {
        std::string ct, it;
        s >> ct >> it;
        p.list = true;
        if (!ply_type(ct, p.count_type) || !ply_type(it, p.type)) fail(path, ln, "unknown list types");
      } else if (!ply_type(t, p.type)) {
        fail(path, ln, "unknown property type '" + t + "'");
      }
      if (!(s >> p.name)) fail(path, ln, "property needs a name");
      elems.back().props.push_back(p);
    } else {
      fail(path, ln, "unknown header keyword '" + tag + "'");
    }
  }
  if (format < 0) fail(path, ln, "no format line");
  PlyReader r{in, format, path};
  TriangleMesh m;
  std::vector<std::uint32_t> poly;
  bool have_vertex = false, have_face = false;
  for (const auto& e : elems) {
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const auto& n = e.props[k].name;
      if (n == "x") ix = static_cast<int>(k);
      if (n == "y") iy = static_cast<int>(k);
      if (n == "z") iz = static_cast<int>(k);
      if (e.props[k].list && (n == "vertex_indices" || n == "vertex_index")) iface = static_cast<int>(k);
    }
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0)) throw RoadError{path + ": element vertex lacks x, y or z"};
    if (is_face && iface < 0) throw RoadError{path + ": element face lacks vertex_indices"};
    have_vertex |= is_vertex;
    have_face |= is_face;
    for (std::size_t row = 0; row < e.count; ++row) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const auto& p = e.props[k];
        if (p.list) {
          const double cnt = r.read(p.count_type);
          if (!(cnt >= 0 && cnt < 1e6)) throw RoadError{path + ": bad list count in " + e.name};
          poly.clear();
          for (int j = 0; j < static_cast<int>(cnt); ++j) {
            const double idx = r.read(p.type);
            if (is_face && static_cast<int>(k) == iface) {
              if (!(idx >= 0 && idx < static_cast<double>(m.vertices.size())))
                throw RoadError{path + ": face " + std::to_string(row) + " has a vertex index out of range"};
              poly.push_back(static_cast<std::uint32_t>(idx));
            }
          }
          if (is_face && static_cast<int>(k) == iface) {
            if (poly.size() < 3) throw RoadError{path + ": face " + std::to_string(row) + " has < 3 vertices"};
            add_polygon(m, poly);
          }
        } else {
          const double val = r.read(p.type);
          if (is_vertex) {
            if (static_cast<int>(k) == ix) v.x() = val;
            if (static_cast<int>(k) == iy) v.y() = val;
            if (static_cast<int>(k) == iz) v.z() = val;
          }
        }
      }
      if (is_vertex) {
        if (!v.allFinite()) throw RoadError{path + ": vertex " + std::to_string(row) + " is not finite"};
        m.vertices.push_back(v);
      }
    }
  }
  if (!have_vertex || !have_face) throw RoadError{path + ": needs element vertex and element face"};
  if (m.triangles.empty()) throw RoadError{path + ": no faces"};
  return m;
}

MeshSurface::MeshSurface(TriangleMesh mesh, const MeshOptions& options)
    : mesh_{std::move(mesh)}, mu_{options.mu} {
  if (mesh_.vertices.empty() || mesh_.triangles.empty()) throw RoadError{"MeshSurface: empty mesh"};
  if (!(mu_ >= 0.0)) throw RoadError{"MeshSurface: mu must be >= 0"};
  if (mesh_.triangles.size() >= (1ull << 32)) throw RoadError{"MeshSurface: too many triangles"};
  const auto nv = mesh_.vertices.size();
  for (std::size_t i = 0; i < nv; ++i)
    if (!mesh_.vertices[i].allFinite()) throw RoadError{"MeshSurface: vertex " + std::to_string(i) + " is not finite"};
  bounds_ = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  std::vector<Eigen::Vector4d> boxes;
  boxes.reserve(mesh_.triangles.size());
  tris_.reserve(mesh_.triangles.size());
  double size_sum = 0.0;
  for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
    const auto& f = mesh_.triangles[t];
    for (auto i : f)
      if (i >= nv) throw RoadError{"MeshSurface: triangle " + std::to_string(t) + " has a vertex index out of range"};
    const Eigen::Vector3d &p0 = mesh_.vertices[f[0]], &p1 = mesh_.vertices[f[1]], &p2 = mesh_.vertices[f[2]];
    Tri tr{};
    tr.x0 = p0.x();
    tr.y0 = p0.y();
    const double e1x = p1.x() - p0.x(), e1y = p1.y() - p0.y(), e2x = p2.x() - p0.x(), e2y = p2.y() - p0.y();
    const double det = e1x * e2y - e2x * e1y;
    Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    const double scale = (p1 - p0).squaredNorm() + (p2 - p0).squaredNorm();
    tr.vertical = !(std::abs(det) > 1e-14 * scale);
    if (n.z() < 0.0) n = -n;
    const double nn = n.norm();
    tr.normal = nn > 0.0 ? Eigen::Vector3d{n / nn} : Eigen::Vector3d::UnitZ();
    if (!tr.vertical) {
      tr.m00 = e2y / det, tr.m01 = -e2x / det, tr.m10 = -e1y / det, tr.m11 = e1x / det;
      tr.a = -n.x() / n.z(), tr.b = -n.y() / n.z();
      tr.c = p0.z() - tr.a * p0.x() - tr.b * p0.y();
    }
    tr.z_min = std::min({p0.z(), p1.z(), p2.z()});
    tr.z_max = std::max({p0.z(), p1.z(), p2.z()});
    tr.z0 = p0.z();
    const Eigen::Vector4d box{std::min({p0.x(), p1.x(), p2.x()}), std::min({p0.y(), p1.y(), p2.y()}),
                              std::max({p0.x(), p1.x(), p2.x()}), std::max({p0.y(), p1.y(), p2.y()})};
    tr.bx0 = box[0], tr.by0 = box[1], tr.bx1 = box[2], tr.by1 = box[3];
    tris_.push_back(tr);
    boxes.push_back(box);
    size_sum += std::max(box[2] - box[0], box[3] - box[1]);
    bounds_.x_min = std::min(bounds_.x_min, box[0]);
    bounds_.y_min = std::min(bounds_.y_min, box[1]);
    bounds_.x_max = std::max(bounds_.x_max, box[2]);
    bounds_.y_max = std::max(bounds_.y_max, box[3]);
  }
  cell_ = options.cell_size > 0.0 ? options.cell_size : size_sum / static_cast<double>(tris_.size());
  if (!(cell_ > 0.0)) cell_ = 1.0;
  // Keep the grid at most ~4 cells per triangle (a mesh with one huge triangle).
  const double area = (bounds_.x_max - bounds_.x_min + cell_) * (bounds_.y_max - bounds_.y_min + cell_);
  const double max_cells = 4.0 * static_cast<double>(tris_.size()) + 16.0;
  if (area / (cell_ * cell_) > max_cells) cell_ = std::sqrt(area / max_cells);
  grid_.build(boxes, cell_);
}

double MeshSurface::mean_cell_load() const {
  return static_cast<double>(grid_.entries()) / static_cast<double>(grid_.nx() * grid_.ny());
}

std::int64_t MeshSurface::find(double x, double y, Pick pick, double z_ref, double& z) const {
  std::int64_t best = -1;
  double best_key = -std::numeric_limits<double>::infinity();
  constexpr double eps = 1e-12;
  for (const std::uint32_t t : grid_.at(x, y)) {
    const Tri& tr = tris_[t];
    if (tr.vertical) continue;
    const double dx = x - tr.x0, dy = y - tr.y0;
    const double l1 = tr.m00 * dx + tr.m01 * dy, l2 = tr.m10 * dx + tr.m11 * dy;
    if (l1 < -eps || l2 < -eps || l1 + l2 > 1.0 + eps) continue;
    const double zt = tr.a * x + tr.b * y + tr.c;
    double key = zt;
    switch (pick) {
      case Pick::top: key = zt; break;
      case Pick::near: key = -std::abs(zt - z_ref); break;
      case Pick::below:
        if (zt > z_ref + 1e-12) continue;
        key = zt;
        break;
    }
    if (key > best_key) best_key = key, best = t, z = zt;
  }
  return best;
}

std::optional<double> MeshSurface::height(double x, double y) const {
  double z;
  if (find(x, y, Pick::top, 0.0, z) < 0) return std::nullopt;
  return z;
}

std::optional<SurfacePoint> MeshSurface::query(double x, double y) const {
  double z;
  const auto t = find(x, y, Pick::top, 0.0, z);
  if (t < 0) return std::nullopt;
  return SurfacePoint{z, tris_[static_cast<std::size_t>(t)].normal, mu_};
}

std::optional<SurfacePoint> MeshSurface::query_near(double x, double y, double z_hint) const {
  double z;
  const auto t = find(x, y, Pick::near, z_hint, z);
  if (t < 0) return std::nullopt;
  return SurfacePoint{z, tris_[static_cast<std::size_t>(t)].normal, mu_};
}

std::optional<SurfacePoint> MeshSurface::ray_down(double x, double y, double z_from) const {
  double z;
  const auto t = find(x, y, Pick::below, z_from, z);
  if (t < 0) return std::nullopt;
  return SurfacePoint{z, tris_[static_cast<std::size_t>(t)].normal, mu_};
}

namespace {
// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}
}  // namespace

std::optional<ClosestPoint> MeshSurface::closest_point(const Eigen::Vector3d& p, double radius) const {
  if (!(radius >= 0.0) || !p.allFinite()) return std::nullopt;
  if (p.x() + radius < bounds_.x_min || p.x() - radius > bounds_.x_max || p.y() + radius < bounds_.y_min ||
      p.y() - radius > bounds_.y_max)
    return std::nullopt;
  const auto i0 = grid_.clamp_x(p.x() - radius), i1 = grid_.clamp_x(p.x() + radius);
  const auto j0 = grid_.clamp_y(p.y() - radius), j1 = grid_.clamp_y(p.y() + radius);
  double best = radius * radius;
  std::optional<ClosestPoint> out;
  for (auto j = j0; j <= j1; ++j) {
    for (auto i = i0; i <= i1; ++i) {
      for (const std::uint32_t t : grid_.cell(i, j)) {
        const Tri& tr = tris_[t];
        if (p.z() - radius > tr.z_max || p.z() + radius < tr.z_min) continue;
        // A lower bound of the distance first: |q - p|^2 = h^2 + |q - p'|^2 for q in the
        // triangle's plane (h the plane distance, p' the foot of p), and |q - p'| is at
        // least the x-y distance of p' from the triangle's x-y box. Most triangles near a
        // sphere fail it once a near one is found (the four-sphere tire contact: 5x fewer
        // exact tests).
        const double h = tr.normal.x() * (p.x() - tr.x0) + tr.normal.y() * (p.y() - tr.y0) + tr.normal.z() * (p.z() - tr.z0);
        const double fx = p.x() - h * tr.normal.x(), fy = p.y() - h * tr.normal.y();
        const double gx = std::max({tr.bx0 - fx, 0.0, fx - tr.bx1}), gy = std::max({tr.by0 - fy, 0.0, fy - tr.by1});
        if (h * h + gx * gx + gy * gy > best) continue;
        const auto& f = mesh_.triangles[t];
        const Eigen::Vector3d q = closest_on_triangle(p, mesh_.vertices[f[0]], mesh_.vertices[f[1]], mesh_.vertices[f[2]]);
        const double d2 = (q - p).squaredNorm();
        if (d2 <= best && (!out || d2 < best || t < out->triangle)) {
          best = d2;
          out = ClosestPoint{q, tr.normal, std::sqrt(d2), t};
        }
      }
    }
  }
  return out;
}

}  // namespace twin::road
