// io::section_cut / section_json (io/section_cut.hpp): the disks of a plane section, against
// the sphere-plane intersection worked out by hand.
#include <cmath>
#include <gtest/gtest.h>
#include "powdem/io/section_cut.hpp"

using powdem::io::Axis;
using V = Eigen::Vector3d;

TEST(SectionCut, DiskRadiiAreTheSpherePlaneIntersections) {
  // Centroid at x = 0 (the four x sum to zero): plane x = 0.
  const std::vector<V> x = {V(0.0, 1.0, 2.0), V(0.6, -1.0, 0.5), V(-1.5, 3.0, 3.0), V(0.9, 0.0, 0.0)};
  const std::vector<double> r = {1.0, 1.0, 1.0, 1.0};
  const std::vector<double> z = {4, 5, 6, 7};
  const auto c = powdem::io::section_cut(x, r, z, Axis::x);
  EXPECT_NEAR(c.plane, 0.0, 1e-15);
  EXPECT_EQ(c.axis_u, 1);
  EXPECT_EQ(c.axis_v, 2);
  ASSERT_EQ(c.disks.size(), 3u);  // |x| = 1.5 >= r: not cut
  const V centroid(0.0, 0.75, 1.375);
  EXPECT_NEAR(c.disks[0].radius, 1.0, 1e-15);                    // centre in the plane
  EXPECT_NEAR(c.disks[1].radius, std::sqrt(1.0 - 0.36), 1e-15);  // d = 0.6
  EXPECT_NEAR(c.disks[2].radius, std::sqrt(1.0 - 0.81), 1e-15);  // d = 0.9
  EXPECT_NEAR(c.disks[0].u, 1.0 - centroid.y(), 1e-15);
  EXPECT_NEAR(c.disks[0].v, 2.0 - centroid.z(), 1e-15);
  EXPECT_EQ(c.disks[2].value, 7);
}

TEST(SectionCut, OffsetPlaneAndJson) {
  const std::vector<V> x = {V(0, 0, -1), V(0, 0, 1)};
  const std::vector<double> r = {0.5, 0.5};
  const std::vector<double> z = {1, 2};
  // Normal z, plane 0.8 above the centroid: cuts only the upper sphere, d = 0.2.
  const auto c = powdem::io::section_cut(x, r, z, Axis::z, 0.8);
  ASSERT_EQ(c.disks.size(), 1u);
  EXPECT_NEAR(c.disks[0].radius, std::sqrt(0.25 - 0.04), 1e-15);
  const auto j = powdem::io::section_json(c, "final", 0.1, "coordination");
  EXPECT_EQ(j["normal"], "z");
  EXPECT_EQ(j["axes"][0], "x");
  EXPECT_EQ(j["axes"][1], "y");
  EXPECT_NEAR(j["plane_offset"].get<double>(), 0.8, 1e-15);
  ASSERT_EQ(j["disks"].size(), 1u);
  EXPECT_NEAR(j["disks"][0][2].get<double>(), std::sqrt(0.21), 1e-5);  // 5 significant digits
  EXPECT_EQ(j["disks"][0][3], 2);
  EXPECT_THROW(powdem::io::section_cut(x, {0.5}, z), std::invalid_argument);
}
