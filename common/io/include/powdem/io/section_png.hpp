#pragma once
// A picture of a plane section through a sample (Fig. 4-style crack views): every particle
// whose sphere meets the plane is drawn as a filled disk of radius sqrt(r^2 - d^2) (d its
// centre's distance to the plane), coloured by a per-particle value (e.g. coordination Z)
// with the viridis colour map, plus a colour bar with min and max ticks.
//
// Tick labels use a built-in 5x7 bitmap font (digits, '.', '-', '+', 'e'): two numbers do not
// justify a font library (FreeType is not among the project's dependencies, and would need a
// font file found at run time); libpng alone keeps the writer dependency-light.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace powdem::io {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

// Viridis (perceptually uniform, readable in grey and by colour-blind viewers): 11 control
// points of the matplotlib map, linear interpolation; t is clamped to [0, 1].
Rgb viridis(double t);

enum class Axis { x = 0, y = 1, z = 2 };

struct SectionOptions {
  Axis normal = Axis::z;
  double offset = 0.0;               // plane position along the normal (m) ...
  bool offset_from_centroid = true;  // ... from the particles' centroid, else absolute
  int width = 800, height = 800;     // pixels
  std::optional<double> value_min, value_max;  // colour scale; default: range over the cut particles
  Rgb background{255, 255, 255};
  bool outline = true;               // 1-pixel dark rim so touching disks stay distinct
  bool colour_bar = true;
};

// Where things went, so a caller (or a test) can locate a particle in the picture.
struct SectionInfo {
  std::size_t particles_cut = 0;
  double plane = 0.0;                // absolute plane coordinate along the normal (m)
  double value_min = 0.0, value_max = 0.0;
  int axis_u = 0, axis_v = 1;        // in-plane axes: picture right = +u, picture up = +v
  double u0 = 0.0, v0 = 0.0;         // world coordinates of the plot area's centre
  double pixels_per_metre = 0.0;
  double centre_px = 0.0, centre_py = 0.0;  // pixel coordinates of (u0, v0)
  // Continuous pixel coordinates (pixel (i, j) covers [i, i+1) x [j, j+1)) of a point's projection.
  Eigen::Vector2d to_pixel(const Eigen::Vector3d& p) const;
};

// values: one per particle. Throws std::runtime_error naming the file for mismatched sizes,
// a non-positive image size, or a PNG write failure.
SectionInfo write_section_png(const std::string& path, const std::vector<Eigen::Vector3d>& x,
                              const std::vector<double>& r, const std::vector<double>& values,
                              const SectionOptions& options = {});

// 8-bit RGB image, rows top to bottom.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // 3 * width * height
  Rgb at(int px, int py) const;
};
void write_png_rgb(const std::string& path, const RgbImage& image);
RgbImage read_png_rgb(const std::string& path);  // any PNG, converted to 8-bit RGB

}  // namespace powdem::io
