#pragma once
// The compiled, immutable description of a mechanism in natural coordinates (see
// docs/model-format.md). A Model holds topology and nominal values only; everything that
// changes during a simulation lives in Data (data.hpp). Compile one with ModelBuilder or
// the YAML loader (twin/models/model_file.hpp); share it as std::shared_ptr<const Model>.
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/mbs/element.hpp"
#include "twin/mbs/vec_expr.hpp"

namespace twin::mbs {

// Bad user input to the model compiler: the message names the file and line (or the
// element) and the problem.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class CoordinateKind { point, vector, angle, distance };

struct CoordinateInfo {
  std::string name;  // "P1.x", "u.z", "theta1"
  CoordinateKind kind = CoordinateKind::point;
};

struct PointInfo {
  std::string name;
  bool fixed = false;
  int coord = -1;            // first of dim coordinates in q; -1 when fixed
  Vec3 position = Vec3::Zero();  // the fixed value, or the initial (approximate) position
};

struct VectorInfo {
  std::string name;
  bool fixed = false;
  int coord = -1;
  Vec3 direction = Vec3::Zero();  // unit length
};

// A constant mass matrix block over a body's coordinates (dense, symmetric).
struct MassBlock {
  std::string body;
  std::vector<int> dofs;
  Eigen::MatrixXd M;
};

struct BodyInfo {
  std::string name;
  double mass = 0.0;
  // Position of a material point with local coordinates c is origin + sum c_k basis[k],
  // each a LocalExpr indexed over q (col == coord): used by outputs and forces.
  LocalExpr origin;
  std::vector<LocalExpr> basis;
  // Reference frame at the initial configuration, to turn world points into local c.
  Vec3 origin_ref = Vec3::Zero();
  Mat3 basis_ref = Mat3::Identity();  // columns: basis vectors (planar: third column e_z)
  Vec3 cog_local = Vec3::Zero();
};

struct InputInfo {
  std::string name;
  std::string unit;
  // The declared range of the input (a by-wire channel's physical limits); values outside
  // are refused where inputs enter (twinctl simulate --inputs, the twin service).
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};

// A named derived quantity written by simulate and published by the observer later.
struct OutputInfo {
  enum class Kind { point, coordinate } kind = Kind::point;
  std::string name;
  LocalExpr expr;  // point outputs: indexed over q (col == coord)
  int coord = -1;  // coordinate outputs
  int derivative = 0;  // 0: position (or coordinate value), 1: velocity, 2: acceleration
};

// Integration settings a model file may give (command-line flags override them).
struct SolverSettings {
  std::string formulation = "ali3p";  // ali3p | matrixr | penalty
  double dt = 1e-3;                   // s
  double alpha = 0.0;                 // penalty factor; 0: chosen from the mass matrix
  double tolerance = 1e-10;           // Newton, on the coordinate update (inf-norm, scaled: integrator.hpp)
  int max_iterations = 25;
  double penalty_xi = 1.0, penalty_omega = 10.0;  // penalty: damping ratio, frequency (rad/s)
  bool full_newton = false;  // refactorize at every Newton iteration (tire contact: fewer iterations)
  double penalty_ratio = 1e6;  // ALI3-P: dt^2/4 alpha |Phi_q row|^2 over the mean mass diagonal
};

struct Model {
  std::string name;
  std::string source;  // file it was compiled from (for messages), or "<builder>"
  int dim = 2;         // 2: planar, 3: spatial
  int nq = 0;          // number of coordinates
  int nc = 0;          // number of constraint equations (rows of Phi)

  std::vector<CoordinateInfo> coords;  // nq
  std::vector<PointInfo> points;
  std::vector<VectorInfo> vectors;
  std::vector<BodyInfo> bodies;
  std::vector<InputInfo> inputs;
  std::vector<OutputInfo> outputs;

  std::vector<MassBlock> mass;  // M = sum of blocks; constant
  Vec3 gravity = Vec3::Zero();  // m/s^2, world frame
  Eigen::VectorXd gravity_force;  // Q_g = integral C^T g dm (nq), constant

  std::vector<std::unique_ptr<Constraint>> constraints;
  std::vector<int> constraint_row;  // first row of each constraint in Phi
  std::vector<std::string> constraint_where;  // "file:line" each came from (may be empty)
  std::vector<std::string> coord_where;       // "file:line" each coordinate came from
  std::vector<std::unique_ptr<Force>> forces;
  int force_state_size = 0;  // sum of the forces' state_size(): Data::force_state

  Eigen::VectorXd q0, qd0;  // initial values from the file (positions may not assemble)
  std::vector<int> given_positions;   // coordinates the assembly keeps (as given)
  std::vector<int> given_velocities;  // coordinates whose initial velocity is prescribed
  std::vector<int> independent;       // matrix-R independent coordinates (empty: automatic)
  SolverSettings solver;

  int coordinate_index(const std::string& name) const;  // -1 when unknown
  int input_index(const std::string& name) const;
  // A diagnostic prefix: "model 'five_bar' (examples/models/five_bar.yaml)".
  std::string where() const;
};

}  // namespace twin::mbs
