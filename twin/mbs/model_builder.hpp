#pragma once
// Builds a Model from points, unit vectors, bodies, joints, drivers and forces, in natural
// coordinates. Bodies add their own rigid-body conditions; joints between bodies that
// share a point or a unit vector need no equations at all (the natural-coordinate way),
// and the joint helpers below add the equations when the entities are distinct.
//
// Every method that can fail on user input throws ModelError; pass `where` (for example
// "five_bar.yaml:12") so the message names the file and line.
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "twin/mbs/model.hpp"
#include "twin/mbs/time_function.hpp"

namespace twin::mbs {

// Collects the coordinates an element touches and gives each a local column.
class ColumnMap {
 public:
  int column(int coord);  // adds coord if new
  const std::vector<int>& dofs() const { return dofs_; }

 private:
  std::vector<int> dofs_;
};

class ModelBuilder {
 public:
  ModelBuilder(std::string name, int dim);

  int dim() const { return dim_; }
  void set_source(std::string file) { source_ = std::move(file); }
  void set_gravity(const Vec3& g) { gravity_ = g; }
  SolverSettings& solver() { return solver_; }

  // --- entities -------------------------------------------------------------------
  PointId add_point(const std::string& name, const Vec3& position, bool fixed = false,
                    const std::string& where = {});
  // A unit vector (normalized here). Moving vectors belong to a body, which adds |u| = 1.
  VectorId add_vector(const std::string& name, const Vec3& direction, bool fixed = false,
                      const std::string& where = {});
  std::optional<PointId> find_point(const std::string& name) const;
  std::optional<VectorId> find_vector(const std::string& name) const;
  const PointInfo& point(PointId p) const { return points_.at(p.index); }
  const VectorInfo& vector(VectorId u) const { return vectors_.at(u.index); }
  // The coordinate of axis (0, 1, 2) of a moving point or vector.
  CoordId point_coord(PointId p, int axis, const std::string& where = {}) const;
  CoordId vector_coord(VectorId u, int axis, const std::string& where = {}) const;
  std::optional<CoordId> find_coord(const std::string& name) const;  // "P1.x", "theta1"
  double initial_value(CoordId c) const { return q0_.at(static_cast<size_t>(c.index)); }
  CoordinateKind coord_kind(CoordId c) const { return coords_.at(static_cast<size_t>(c.index)).kind; }
  const BodyInfo& body(int b) const { return bodies_.at(static_cast<size_t>(b)); }

  // Relative angle from direction `from` to direction `to` (planar: about +z; spatial:
  // about `axis`, which must be perpendicular to both). NaN initial: measured from the
  // initial positions. Adds the coordinate and one equation (constraints.hpp); the
  // lengths of both directions must be fixed by their bodies.
  CoordId add_angle(const std::string& name, const VecExpr& from, const VecExpr& to,
                    double initial, const std::optional<VecExpr>& axis = std::nullopt,
                    const std::string& where = {});
  // Distance from a to b: along `axis` (a unit-length expression) when given, else the
  // Euclidean distance (do not use it where the distance may reach zero).
  CoordId add_distance(const std::string& name, PointId a, PointId b, double initial,
                       const std::optional<VecExpr>& axis = std::nullopt,
                       const std::string& where = {});
  // The same between any two locations (points or body-fixed material points).
  CoordId add_distance(const std::string& name, const VecExpr& a, const VecExpr& b, double initial,
                       const std::optional<VecExpr>& axis = std::nullopt,
                       const std::string& where = {});

  // --- bodies ---------------------------------------------------------------------
  // Uniform slender bar from i to j (mass 0: a massless rigid link). Its length is
  // `length` when given (then the initial positions may be approximate: the assembly
  // closes the loop), else the distance between the initial positions.
  int add_bar(const std::string& name, PointId i, PointId j, double mass,
              const std::string& where = {},
              double length = std::numeric_limits<double>::quiet_NaN());
  // Planar rigid body: the first two points define its frame, further points are fixed
  // to it (linear constraints). cog in world coordinates at the initial configuration,
  // inertia about the cog (kg m^2).
  int add_planar_body(const std::string& name, const std::vector<PointId>& points,
                      double mass, const Vec3& cog, double inertia_cog,
                      const std::string& where = {});
  // Spatial rigid body: the first point and three non-coplanar basis directions taken
  // from (further points - first point) and the unit vectors, in that order, define its
  // frame; any further points/vectors are fixed to it. cog in world coordinates at the
  // initial configuration, inertia tensor about the cog in world axes.
  int add_spatial_body(const std::string& name, const std::vector<PointId>& points,
                       const std::vector<VectorId>& vectors, double mass, const Vec3& cog,
                       const Mat3& inertia_cog, const std::string& where = {});
  // A balanced rotor on a spatial body `carrier` (a wheel on its knuckle): axis and
  // reference are unit vectors of the carrier, perpendicular; the inertia tensor about
  // the cog (world axes, initial configuration) must be symmetric about the axis. Adds
  // the coordinate `spin`, the rotor's angle from `reference` about the axis (no
  // equation: the rotor has no unit vectors of its own), lumps its mass and transverse
  // inertia into the carrier and adds the gyroscopic coupling (twin/mbs/rotor.hpp).
  // Material points of the rotor off its axis cannot be referred to.
  CoordId add_rotor(const std::string& name, int carrier, VectorId axis, VectorId reference, double mass,
                    const Vec3& cog, const Mat3& inertia_cog, const std::string& spin,
                    double initial_angle = 0.0, const std::string& where = {});
  void add_point_mass(PointId p, double mass, const std::string& where = {});
  std::optional<int> find_body(const std::string& name) const;
  // The material point of a body that is at world_ref in the initial configuration.
  VecExpr body_point(int body, const Vec3& world_ref) const;

  // --- joints between distinct entities ---------------------------------------------
  void add_coincident(const std::string& label, PointId a, PointId b);  // revolute (2D) / spherical (3D)
  void add_point_on_line(const std::string& label, PointId p, PointId on, const VecExpr& direction);
  void add_point_on_plane(const std::string& label, PointId p, PointId on, const VecExpr& normal);
  // The same between locations: p and `on` may be body-fixed material points (a strut's
  // top mount on the chassis sliding on the strut axis of a knuckle, say).
  void add_point_on_line(const std::string& label, const VecExpr& p, const VecExpr& on, const VecExpr& direction);
  void add_point_on_plane(const std::string& label, const VecExpr& p, const VecExpr& on, const VecExpr& normal);
  // A massless rigid link between two locations: |a - b| = length (> 0). Natural
  // coordinates' way to hold a wishbone's ball joint at its arm's length from each inboard
  // pivot without giving the arm coordinates of its own (the arm's mass goes to the bodies
  // it joins).
  void add_link(const std::string& label, const VecExpr& a, const VecExpr& b, double length);
  // A link from `a` to the point b + r along (a unit-length expression: a body's unit
  // vector), r a new distance coordinate named `slide` (initial value `initial`): a
  // steering rack's tie rod, r the rack travel (drive it with add_driver). The link's
  // length is |a - (b + r along)| at the initial positions unless `length` is given.
  CoordId add_sliding_link(const std::string& label, const VecExpr& a, const VecExpr& b, const VecExpr& along,
                           const std::string& slide, double initial,
                           double length = std::numeric_limits<double>::quiet_NaN(),
                           const std::string& where = {});
  void add_parallel(const std::string& label, const VecExpr& a, const VecExpr& b);
  void add_perpendicular(const std::string& label, const VecExpr& a, const VecExpr& b);
  // Spatial revolute between bodies with points a, b (coincident) and axes u, v (equal).
  void add_revolute(const std::string& label, PointId a, PointId b, VectorId u, VectorId v);
  // Cylindrical: point b on the line (a, u); u parallel to v.
  void add_cylindrical(const std::string& label, PointId a, VectorId u, PointId b, VectorId v);
  // Planar prismatic: point b (body 2) on the line through a along `direction` (body 1),
  // and the angle between w1 (a direction of body 1) and w2 (of body 2) kept at its
  // initial value.
  void add_prismatic(const std::string& label, PointId a, const VecExpr& direction, PointId b,
                     const VecExpr& w1, const VecExpr& w2);
  // Spatial prismatic: b on the line (a, u1); body 2's axis u2 parallel to u1; and no
  // rotation about the axis: v1 . v2 kept at its initial value (v1, v2 perpendicular to
  // the axis, of body 1 and body 2).
  void add_prismatic_spatial(const std::string& label, PointId a, VectorId u1, VectorId v1,
                             PointId b, VectorId u2, VectorId v2);
  // Universal: coincident points, perpendicular unit vectors u (body 1) and v (body 2).
  void add_universal(const std::string& label, PointId a, PointId b, VectorId u, VectorId v);

  // --- primitive equations --------------------------------------------------------
  void add_dot(const std::string& label, const VecExpr& a, const VecExpr& b, double value);
  void add_cross(const std::string& label, const VecExpr& a, const VecExpr& b);  // a x b = 0
  void add_linear(const std::string& label, const VecExpr& a);                     // a = 0
  // Coordinate c = f(t) (or = an input): kinematic guidance.
  void add_driver(const std::string& label, CoordId c, const TimeFunction& f);
  int add_input(const std::string& name, const std::string& unit = {},
                double min = -std::numeric_limits<double>::infinity(),
                double max = std::numeric_limits<double>::infinity());
  std::optional<int> find_input(const std::string& name) const;

  // --- forces ---------------------------------------------------------------------
  // A force element built over compile()d expressions; its dofs must be set (from the
  // ColumnMap used to compile them) and its label given.
  void add_force(std::unique_ptr<Force> force);
  LocalExpr compile(const VecExpr& e, ColumnMap& cols) const;
  int compile_coord(CoordId c, ColumnMap& cols) const;  // local column of a coordinate

  // --- outputs and initial conditions -----------------------------------------------
  // derivative: 0 the value, 1 its velocity, 2 its acceleration (from Data::qdd).
  void add_point_output(const std::string& name, const VecExpr& e, int derivative = 0);
  void add_coordinate_output(const std::string& name, CoordId c, int derivative = 0);
  void set_initial_position(CoordId c, double value, bool given = true);  // given: assembly keeps it
  void set_initial_velocity(CoordId c, double value);
  void set_independent(const std::vector<CoordId>& z);

  // Where the next equations come from ("file.yaml:12"), for kinematic error messages.
  void set_context(std::string where) { context_ = std::move(where); }

  // Compiles and checks the model (throws ModelError). The builder is left empty.
  Model build();

 private:
  int add_coordinate(const std::string& name, CoordinateKind kind, double initial);
  void add_constraint(std::unique_ptr<Constraint> c, const std::string& label);
  void check_name(const std::string& name, const std::string& where) const;
  // A text key of an expression's terms (for rigid_dots_).
  static std::string expr_key(const VecExpr& e);
  std::set<std::string> rigid_dots_;  // the spatial bodies' dot-product equations so far
  Vec3 value_at_initial(const VecExpr& e) const;
  void add_mass_block(const std::string& body, const std::vector<int>& dofs,
                      const Eigen::MatrixXd& M);
  // A rigid mass (cog in world coordinates, inertia about it in world axes, at the
  // initial configuration) moving with the spatial body `body`.
  void add_spatial_mass(int body, const std::string& label, double mass, const Vec3& cog, const Mat3& inertia_cog);
  void add_gravity_terms(const std::vector<int>& dofs, const Eigen::MatrixXd& C_mean_mass);

  std::string name_, source_ = "<builder>";
  int dim_ = 2;
  Vec3 gravity_ = Vec3::Zero();
  SolverSettings solver_;
  std::vector<CoordinateInfo> coords_;
  std::vector<double> q0_, qd0_;
  std::vector<PointInfo> points_;
  std::vector<VectorInfo> vectors_;
  std::vector<BodyInfo> bodies_;
  std::vector<InputInfo> inputs_;
  std::vector<OutputInfo> outputs_;
  std::vector<MassBlock> mass_;
  std::vector<std::pair<std::vector<int>, Eigen::MatrixXd>> first_moments_;  // per body: dofs, integral C dm
  std::vector<std::unique_ptr<Constraint>> constraints_;
  std::vector<std::unique_ptr<Force>> forces_;
  std::vector<int> given_positions_, given_velocities_, independent_;
  std::vector<std::string> coord_where_;  // where each coordinate was declared
  std::vector<std::string> constraint_where_;
  std::string context_;
  struct BodyExprs {
    VecExpr origin;
    std::vector<VecExpr> basis;
  };
  std::vector<BodyExprs> body_exprs_;
};

}  // namespace twin::mbs
