#pragma once
// Sensor models of an observer: what a sensor would read from a state of the model. Each
// is a function h(q, qd, qdd) of the coordinates, velocities and accelerations, with its
// gradients (finite differences over the few coordinates it depends on: an encoder reads
// one, a body sensor the coordinates of its body's frame).
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/model.hpp"

namespace twin::observer {

enum class SensorKind {
  encoder,        // a coordinate's value (a joint's angle or distance), rad or m
  gyroscope,      // angular rate of a body, rad/s: planar about z; spatial about a body axis
  accelerometer,  // specific force (acceleration minus gravity) at a body point along a body axis, m/s^2
  position,       // a world component of a body point, m
  wheel_speed,    // rad/s: a coordinate's rate (a rotor's spin), or a planar body's angular
                  // rate relative to another body (a wheel relative to its fork or knuckle)
  distance,       // m: between a point of a body and a point of another body (or of the world):
                  // a suspension string potentiometer, a laser ride-height sensor over a flat floor
  odometer,       // m/s: a drivetrain's speed odometry, `radius` times the mean spin rate of
                  // `coordinates` (the driven wheels behind an open differential, whose mean is
                  // the motor's speed through the gear: an ESC's or a gearbox sensor's speed)
};
// "encoder" | "gyroscope" | "accelerometer" | "position" | "wheel_speed" | "distance" | "odometer"
SensorKind parse_sensor_kind(const std::string& s);
std::string to_string(SensorKind k);

// A sensor as a user declares it (observer configuration, scenario).
struct SensorSpec {
  std::string name;
  SensorKind kind = SensorKind::encoder;
  std::string coordinate;  // encoder, wheel_speed: the coordinate it reads
  std::vector<std::string> coordinates;  // odometer: the spin coordinates it averages
  double radius = 0.0;     // odometer: m, the rolling radius that turns spin into speed
  std::string body;        // gyroscope, accelerometer, position, wheel_speed, distance: the body it sits on
  mbs::Vec3 at = mbs::Vec3::Zero();  // accelerometer, position, distance: local coordinates on the body's frame
  // wheel_speed: the body the rate is taken relative to; distance: the body of the other
  // end (empty: the other end is the world point `to`).
  std::string relative_to;
  // distance: the other end, as the model file writes points (world coordinates in the
  // reference configuration), on relative_to or fixed in the world.
  mbs::Vec3 to = mbs::Vec3::Zero();
  int axis = 0;            // body axis (gyroscope 3D, accelerometer) or world axis (position): 0, 1, 2
  // Where and along what the sensor sits as the model file writes points: world
  // coordinates in the model's reference configuration (NaN: not given). `site` replaces
  // `at` (which counts in the body's basis vectors, not in metres, when they are not unit
  // vectors); `direction` replaces `axis` of a gyroscope or accelerometer with any
  // body-fixed direction.
  mbs::Vec3 site = mbs::Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  mbs::Vec3 direction = mbs::Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double sigma = 0.0;      // standard deviation of the noise, SI units
  // The filter's uncertainty of its model's prediction of this reading, SI units: what the
  // model's own error puts on it (an accelerometer reads the dynamics, and a model whose
  // gravity is 10 % off predicts its readings about 10 % off). The filter's R adds it to
  // sigma in quadrature; a synthetic session's readings carry sigma alone.
  double model_sigma = 0.0;
  double rate = 0.0;       // Hz; 0: one sample per filter step
  // Accelerometer: the gravity it reads against, m/s^2 in world axes; NaN (default): the
  // model's. The local gravity is a fact of the site the sensor is in; a model whose
  // gravity is off (the observer benchmark's model error) should not pass that error to
  // the sensor model too.
  mbs::Vec3 gravity = mbs::Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
};

// A sensor compiled against a model. Construction checks the spec (unknown body or
// coordinate, axis out of range, sigma not positive) and throws std::invalid_argument
// naming the sensor and the field.
class Sensor {
 public:
  Sensor(const mbs::Model& m, const SensorSpec& spec);
  const SensorSpec& spec() const { return spec_; }
  const std::string& name() const { return spec_.name; }
  double sigma() const { return spec_.sigma; }
  // The standard deviation the filter gives the reading's innovation: sigma and model_sigma.
  double filter_sigma() const { return std::hypot(spec_.sigma, spec_.model_sigma); }
  // The coordinates h depends on (its gradients are zero elsewhere).
  const std::vector<int>& support() const { return support_; }
  bool reads_accelerations() const { return spec_.kind == SensorKind::accelerometer; }
  bool reads_velocities() const {
    return spec_.kind == SensorKind::gyroscope || spec_.kind == SensorKind::wheel_speed || spec_.kind == SensorKind::odometer;
  }

  double measure(const mbs::Data& d) const { return h(d.q.data(), d.qd.data(), d.qdd.data()); }
  // dh/dq, dh/dqd, dh/dqdd at d (each nq long, overwritten), in closed form.
  void gradients(const mbs::Data& d, double* hq, double* hqd, double* hqdd) const;
  // The same by central differences over the support (the check of gradients()).
  void numeric_gradients(const mbs::Data& d, double* hq, double* hqd, double* hqdd) const;

 private:
  double h(const double* q, const double* qd, const double* qdd) const;
  const mbs::Model* m_;
  SensorSpec spec_;
  int coord_ = -1;
  const mbs::BodyInfo* body_ = nullptr;
  const mbs::BodyInfo* other_ = nullptr;  // wheel_speed, distance: relative_to
  mbs::Vec3 gravity_ = mbs::Vec3::Zero();  // accelerometer
  mbs::Vec3 at_ = mbs::Vec3::Zero();       // local coordinates of the sensor's point
  mbs::Vec3 axis_ = mbs::Vec3::Zero();     // local coefficients of its body-fixed axis
  mbs::Vec3 to_ = mbs::Vec3::Zero();       // distance: the other end, local to other_ (or world)
  std::vector<int> support_;
  mutable Eigen::VectorXd xq_, xqd_, xqdd_;  // perturbed copies for numeric_gradients()
};

// The angular velocity (world axes) of a spatial body with three basis vectors, and its
// frame U (the basis vectors as columns) when asked.
mbs::Vec3 angular_velocity(const mbs::BodyInfo& b, const double* q, const double* qd, mbs::Mat3* frame = nullptr);

// One reading of a sensor at its source time.
struct Measurement {
  int sensor = -1;  // index in the observer's sensor list
  double t = 0.0;   // s
  double value = 0.0;
};

}  // namespace twin::observer
