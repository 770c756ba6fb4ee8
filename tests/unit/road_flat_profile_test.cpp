// Flat planes and longitudinal profile tables (the seed scooter track).
#include "twin/road/flat.hpp"
#include "twin/road/profile.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace twin::road {
namespace {

TEST(RoadFlat, HeightNormalAndSlope) {
  FlatParams p;
  p.z0 = 0.5;
  p.slope = 0.1;
  p.bank = -0.05;
  p.mu = 0.8;
  const FlatSurface s{p};
  const auto q = s.query(3.0, -2.0);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->z, 0.5 + std::tan(0.1) * 3.0 + std::tan(-0.05) * -2.0, 1e-15);
  EXPECT_NEAR(q->normal.norm(), 1.0, 1e-15);
  EXPECT_GT(q->normal.z(), 0.0);
  // The normal is perpendicular to both tangents of the plane.
  EXPECT_NEAR(q->normal.dot(Eigen::Vector3d{1.0, 0.0, std::tan(0.1)}), 0.0, 1e-15);
  EXPECT_NEAR(q->normal.dot(Eigen::Vector3d{0.0, 1.0, std::tan(-0.05)}), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(q->mu, 0.8);
  EXPECT_EQ(*s.height(3.0, -2.0), q->z);
}

TEST(RoadFlat, BoundsGiveNoRoadOutside) {
  FlatParams p;
  p.bounds = {0.0, 10.0, -1.0, 1.0};
  const FlatSurface s{p};
  EXPECT_TRUE(s.query(5.0, 0.0));
  EXPECT_FALSE(s.query(10.5, 0.0));
  EXPECT_FALSE(s.height(5.0, 1.5));
  EXPECT_FALSE(s.ray_down(5.0, 0.0, -1.0));  // the road is above the ray's start
  EXPECT_TRUE(s.ray_down(5.0, 0.0, 1.0));
}

TEST(RoadFlat, RejectsBadInput) {
  FlatParams p;
  p.slope = 2.0;
  EXPECT_THROW(FlatSurface{p}, RoadError);
  p = {};
  p.mu = -1.0;
  EXPECT_THROW(FlatSurface{p}, RoadError);
}

TEST(RoadProfile, PiecewiseLinearAndNormals) {
  const ProfileSurface s{{0.0, 1.0, 3.0}, {0.0, 0.1, -0.1}, 0.9, -2.0, 2.0};
  EXPECT_NEAR(*s.height(0.5, 0.0), 0.05, 1e-15);
  EXPECT_NEAR(*s.height(2.0, 1.0), 0.0, 1e-15);
  const auto q = s.query(2.0, 0.0);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->normal.dot(Eigen::Vector3d{1.0, 0.0, -0.1}), 0.0, 1e-15);
  EXPECT_FALSE(s.query(-0.1, 0.0));
  EXPECT_FALSE(s.query(3.1, 0.0));
  EXPECT_FALSE(s.query(1.0, 2.5));
  EXPECT_TRUE(s.query(3.0, 0.0));
  EXPECT_THROW((ProfileSurface{{0.0, 0.0}, {0.0, 0.0}}), RoadError);
  EXPECT_THROW((ProfileSurface{{0.0}, {0.0}}), RoadError);
}

TEST(RoadProfile, ScooterTrackGeometry) {
  const ScooterTrackParams p;  // 7 steps, 2 mm x 8 cm, pitch 0.65 m, 1 mm ramps
  const ProfileSurface s = make_scooter_track(p);
  int plateaus = 0;
  for (int k = 0; k < 7; ++k) {
    const double s0 = p.first_step_x + k * p.pitch;
    EXPECT_EQ(*s.height(s0 - 1e-4, 0.0), 0.0);
    EXPECT_NEAR(*s.height(s0 + 0.5 * p.edge_length, 0.0), 0.001, 1e-12);  // half-way up the ramp
    for (double f : {0.0, 0.25, 0.5, 1.0}) {
      EXPECT_NEAR(*s.height(s0 + p.edge_length + f * p.plateau_length, 0.0), 0.002, 1e-15);
    }
    EXPECT_NEAR(*s.height(s0 + 2 * p.edge_length + p.plateau_length, 0.0), 0.0, 1e-12);
    EXPECT_EQ(*s.height(s0 + 0.3, 0.0), 0.0);  // between steps
    ++plateaus;
  }
  EXPECT_EQ(plateaus, 7);
  EXPECT_EQ(*s.height(p.first_step_x + 7 * p.pitch, 0.0), 0.0);  // no eighth step
  // Length of road above 1 mm: 7 x (plateau + one edge length) for linear ramps.
  double above = 0.0;
  const double dx = 1e-5;
  for (double x = 0.0; x < p.x_end; x += dx) above += (*s.height(x, 0.0) > 0.001) ? dx : 0.0;
  EXPECT_NEAR(above, 7 * (p.plateau_length + p.edge_length), 7 * 2 * dx);
}

TEST(RoadProfile, ScooterTrackRoundedEdges) {
  ScooterTrackParams p;
  p.edge = EdgeShape::rounded;
  p.edge_length = 0.004;
  const ProfileSurface s = make_scooter_track(p);
  const double s0 = p.first_step_x;
  EXPECT_NEAR(*s.height(s0 + 0.5 * p.edge_length, 0.0), 0.001, 1e-12);
  EXPECT_NEAR(*s.height(s0 + 0.25 * p.edge_length, 0.0), 0.002 * 0.5 * (1 - std::cos(M_PI / 4)), 2e-6);
  EXPECT_NEAR(*s.height(s0 + p.edge_length + 0.04, 0.0), 0.002, 1e-15);
  p.pitch = 0.05;
  EXPECT_THROW(make_scooter_track(p), RoadError);
}

}  // namespace
}  // namespace twin::road
