#pragma once
// Triangle-mesh road surfaces (surveyed roads, the terrain service's mesh).
//
// A TriangleMesh is vertices (world frame, m) and triangles (indices into vertices,
// counter-clockwise or not: normals are oriented up for vertical queries). MeshSurface
// indexes it with a uniform x-y bin grid (each triangle binned by its x-y bounding box)
// and answers:
//   - query/height(x, y): the top-most triangle whose x-y projection holds (x, y)
//     (barycentric point-in-triangle test, inclusive edges with a 1e-12 tolerance);
//     z from the triangle's plane, normal = its face normal with normal.z() > 0;
//   - query_near(x, y, z_hint): the triangle over (x, y) whose height is nearest z_hint
//     (bridges, overhangs);
//   - ray_down(x, y, z_from): the highest triangle at or below z_from;
//   - closest_point(p, radius): the point of the mesh nearest the 3-D point p within
//     radius (sphere contact: the car model's 4 spheres per tire);
// all const, thread-safe and allocation-free. Triangles with a zero x-y area (vertical
// walls) are skipped by the vertical queries and used by closest_point.
#include "twin/road/grid_index.hpp"
#include "twin/road/surface.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace twin::road {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;               // m, world frame
  std::vector<std::array<std::uint32_t, 3>> triangles;  // vertex indices
};

// Wavefront OBJ: "v x y z" and "f i j k ..." (1-based or negative indices, "i/t/n"
// forms; polygons are split into a triangle fan, so quads give 2 triangles); vt, vn, o,
// g, s, usemtl, mtllib and comments are ignored. Throws RoadError "path:line: ...".
TriangleMesh load_obj(const std::string& path);

// PLY, ascii or binary (little/big endian): element vertex with properties x, y, z (any
// scalar type) and element face with a list property vertex_indices (or vertex_index);
// other elements and properties are skipped. Faces with more than 3 vertices are split
// into a fan. Throws RoadError "path:line: ..." (header) or "path: ..." (data).
TriangleMesh load_ply(const std::string& path);

struct MeshOptions {
  double cell_size = 0.0;  // m, edge of the bin grid's cells; 0: the mean x-y
                           // bounding-box size of the triangles (fastest in bench_road)
  double mu = 1.0;         // friction scale of the whole mesh
};

struct ClosestPoint {
  Eigen::Vector3d point;   // nearest point on the mesh, m
  Eigen::Vector3d normal;  // face normal of its triangle (oriented with normal.z() >= 0)
  double distance = 0.0;   // |p - point|, m
  std::uint32_t triangle = 0;
};

class MeshSurface final : public Surface {
 public:
  // Throws RoadError on an index out of range, a non-finite vertex or an empty mesh.
  explicit MeshSurface(TriangleMesh mesh, const MeshOptions& options = {});

  std::optional<SurfacePoint> query(double x, double y) const override;
  std::optional<double> height(double x, double y) const override;
  Bounds bounds() const override { return bounds_; }
  std::optional<SurfacePoint> ray_down(double x, double y, double z_from) const override;

  std::optional<SurfacePoint> query_near(double x, double y, double z_hint) const;
  std::optional<ClosestPoint> closest_point(const Eigen::Vector3d& p, double radius) const;

  const TriangleMesh& mesh() const { return mesh_; }
  double cell_size() const { return cell_; }
  // Mean number of triangles per grid cell (index entries / cells).
  double mean_cell_load() const;

 private:
  struct Tri {                // precomputed per triangle
    double x0, y0;            // first vertex, x-y
    double m00, m01, m10, m11;  // inverse of the 2x2 x-y edge matrix (barycentric)
    double a, b, c;           // plane z = a x + b y + c
    double z_min, z_max;
    double z0;                // first vertex, z
    double bx0, by0, bx1, by1;  // x-y bounding box
    bool vertical;            // zero x-y area
    Eigen::Vector3d normal;   // unit, z >= 0
  };
  enum class Pick { top, near, below };
  // The triangle over (x, y) chosen by `pick` (z_ref: hint or ceiling), or -1.
  std::int64_t find(double x, double y, Pick pick, double z_ref, double& z) const;

  TriangleMesh mesh_;
  std::vector<Tri> tris_;
  detail::GridIndex grid_;
  Bounds bounds_;
  double cell_ = 1.0, mu_ = 1.0;
};

}  // namespace twin::road
