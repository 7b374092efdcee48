#include <gtest/gtest.h>

#include <cmath>

#include "format_test_util.hpp"
#include "powdem/io/section_png.hpp"

using namespace powdem::io;
using powdem::test::ScratchDir;

TEST(SectionPng, ViridisEndsAndMidpoint) {
  // matplotlib viridis: #440154 at 0, #21918c at 0.5, #fde725 at 1.
  EXPECT_EQ(viridis(0.0), (Rgb{0x44, 0x01, 0x54}));
  EXPECT_EQ(viridis(0.5), (Rgb{0x21, 0x91, 0x8c}));
  EXPECT_EQ(viridis(1.0), (Rgb{0xfd, 0xe7, 0x25}));
  EXPECT_EQ(viridis(-3.0), viridis(0.0));
  EXPECT_EQ(viridis(7.0), viridis(1.0));
  // lightness rises monotonically along the map (a perceptual map, unlike a rainbow)
  double prev = -1;
  for (int i = 0; i <= 100; ++i) {
    const Rgb c = viridis(i / 100.0);
    const double y = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
    EXPECT_GT(y, prev - 0.5) << i;
    prev = y;
  }
}

TEST(SectionPng, TwoParticlesColouredByValue) {
  ScratchDir dir;
  // Two spheres of radius 1 cut by z = 0.5 (one centred on it, one 0.6 away), a third that
  // misses the plane; values 2 and 8 span the scale, so the disks take the map's two ends.
  const std::vector<Eigen::Vector3d> x{{-2, 0, 0.5}, {2, 0, 1.1}, {0, 3, 5}};
  const std::vector<double> r{1.0, 1.0, 1.0}, z{2.0, 8.0, 100.0};
  SectionOptions o;
  o.offset = 0.5;
  o.offset_from_centroid = false;
  const SectionInfo info = write_section_png(dir.path("s.png"), x, r, z, o);
  EXPECT_EQ(info.particles_cut, 2u);
  EXPECT_DOUBLE_EQ(info.value_min, 2.0);
  EXPECT_DOUBLE_EQ(info.value_max, 8.0);
  const RgbImage img = read_png_rgb(dir.path("s.png"));
  ASSERT_EQ(img.width, 800);
  ASSERT_EQ(img.height, 800);
  const Eigen::Vector2d c0 = info.to_pixel(x[0]), c1 = info.to_pixel(x[1]);
  EXPECT_EQ(img.at(static_cast<int>(c0.x()), static_cast<int>(c0.y())), viridis(0.0));
  EXPECT_EQ(img.at(static_cast<int>(c1.x()), static_cast<int>(c1.y())), viridis(1.0));
  // Disk radii: 1 for the centred sphere, sqrt(1 - 0.36) = 0.8 for the other.
  const double s = info.pixels_per_metre;
  const int y1 = static_cast<int>(c1.y());
  EXPECT_EQ(img.at(static_cast<int>(c1.x() + 0.7 * s), y1), viridis(1.0));
  EXPECT_EQ(img.at(static_cast<int>(c1.x() + 0.9 * s), y1), o.background);
  EXPECT_EQ(img.at(static_cast<int>(c0.x() + 0.9 * s), static_cast<int>(c0.y())), viridis(0.0));
  // Between the disks and where the missed sphere projects: background.
  EXPECT_EQ(img.at(static_cast<int>(0.5 * (c0.x() + c1.x())), y1), o.background);
  const Eigen::Vector2d c2 = info.to_pixel(x[2]);
  EXPECT_EQ(img.at(static_cast<int>(c2.x()), static_cast<int>(c2.y())), o.background);
  // Picture up is +y: the third particle (y = 3) lies above the others.
  EXPECT_LT(c2.y(), c0.y());
  // The colour bar shows the map's top colour near its top, right of the plot.
  bool found_top = false, found_bottom = false;
  for (int px = 600; px < 800; ++px) {
    for (int py = 0; py < 100; ++py) found_top |= img.at(px, py) == viridis(1.0);
    for (int py = 700; py < 800; ++py) found_bottom |= img.at(px, py) == viridis(0.0);
  }
  EXPECT_TRUE(found_top);
  EXPECT_TRUE(found_bottom);
}

TEST(SectionPng, SizeAxisAndScaleOptions) {
  ScratchDir dir;
  const std::vector<Eigen::Vector3d> x{{0, 0, 0}, {0, 0, 3}};
  SectionOptions o;
  o.normal = Axis::x;  // plane x = centroid = 0 cuts both
  o.width = 300;
  o.height = 200;
  o.value_min = 0.0;
  o.value_max = 10.0;
  o.colour_bar = false;
  const SectionInfo info = write_section_png(dir.path("x.png"), x, {1.0, 1.0}, {5.0, 10.0}, o);
  EXPECT_EQ(info.particles_cut, 2u);
  EXPECT_EQ(info.axis_u, 1);  // y to the right, z up
  EXPECT_EQ(info.axis_v, 2);
  const RgbImage img = read_png_rgb(dir.path("x.png"));
  EXPECT_EQ(img.width, 300);
  EXPECT_EQ(img.height, 200);
  const Eigen::Vector2d c0 = info.to_pixel(x[0]), c1 = info.to_pixel(x[1]);
  EXPECT_EQ(img.at(static_cast<int>(c0.x()), static_cast<int>(c0.y())), viridis(0.5));
  EXPECT_EQ(img.at(static_cast<int>(c1.x()), static_cast<int>(c1.y())), viridis(1.0));
  EXPECT_LT(c1.y(), c0.y());
  EXPECT_THROW(write_section_png(dir.path("e.png"), x, {1.0}, {1.0, 2.0}), std::runtime_error);
  EXPECT_THROW(read_png_rgb(dir.path("missing.png")), std::runtime_error);
}
