#include "powdem/io/section_png.hpp"

#include <png.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace powdem::io {

namespace {
// matplotlib viridis at t = 0, 0.1, ..., 1 (sRGB).
constexpr std::array<std::array<std::uint8_t, 3>, 11> viridis_table{{{68, 1, 84},
                                                                     {72, 36, 117},
                                                                     {65, 68, 135},
                                                                     {53, 95, 141},
                                                                     {42, 120, 142},
                                                                     {33, 145, 140},
                                                                     {34, 168, 132},
                                                                     {68, 191, 112},
                                                                     {122, 209, 81},
                                                                     {189, 223, 38},
                                                                     {253, 231, 37}}};

// 5x7 glyphs (rows top to bottom, bit 4 = leftmost column), the classic HD44780 shapes.
struct Glyph {
  char c;
  std::array<std::uint8_t, 7> rows;
};
constexpr std::array<Glyph, 14> font{{{'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
                                      {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
                                      {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
                                      {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
                                      {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
                                      {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
                                      {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
                                      {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
                                      {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
                                      {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
                                      {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}},
                                      {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}},
                                      {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}},
                                      {'e', {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E}}}};

struct Canvas {
  RgbImage& img;
  void put(int px, int py, Rgb c) {
    if (px < 0 || py < 0 || px >= img.width || py >= img.height) return;
    const std::size_t k = 3 * (static_cast<std::size_t>(py) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(px));
    img.rgb[k] = c.r;
    img.rgb[k + 1] = c.g;
    img.rgb[k + 2] = c.b;
  }
  // Text with its top-left corner at (px, py), each font pixel drawn as scale x scale.
  void text(int px, int py, const std::string& s, int scale, Rgb c) {
    for (char ch : s) {
      const auto g = std::find_if(font.begin(), font.end(), [&](const Glyph& f) { return f.c == ch; });
      if (g != font.end()) {
        for (int row = 0; row < 7; ++row)
          for (int col = 0; col < 5; ++col)
            if (g->rows[static_cast<std::size_t>(row)] & (0x10 >> col))
              for (int a = 0; a < scale; ++a)
                for (int b = 0; b < scale; ++b) put(px + col * scale + a, py + row * scale + b, c);
      }
      px += 6 * scale;
    }
  }
};

std::string tick_label(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 3);
  return std::string(buf, res.ptr);
}
}  // namespace

Rgb viridis(double t) {
  if (!(t > 0.0)) t = 0.0;  // NaN goes to the bottom of the map
  if (t > 1.0) t = 1.0;
  const double s = t * 10.0;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(s), 9);
  const double f = s - static_cast<double>(i);
  Rgb c;
  auto mix = [&](int k) {
    return static_cast<std::uint8_t>(std::lround((1.0 - f) * viridis_table[i][static_cast<std::size_t>(k)] +
                                                 f * viridis_table[i + 1][static_cast<std::size_t>(k)]));
  };
  c.r = mix(0);
  c.g = mix(1);
  c.b = mix(2);
  return c;
}

Eigen::Vector2d SectionInfo::to_pixel(const Eigen::Vector3d& p) const {
  return {centre_px + (p[axis_u] - u0) * pixels_per_metre, centre_py - (p[axis_v] - v0) * pixels_per_metre};
}

Rgb RgbImage::at(int px, int py) const {
  const std::size_t k = 3 * (static_cast<std::size_t>(py) * static_cast<std::size_t>(width) + static_cast<std::size_t>(px));
  return Rgb{rgb.at(k), rgb.at(k + 1), rgb.at(k + 2)};
}

void write_png_rgb(const std::string& path, const RgbImage& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw std::runtime_error(path + ": image buffer does not match its size");
  }
  png_image p{};
  p.version = PNG_IMAGE_VERSION;
  p.width = static_cast<png_uint_32>(image.width);
  p.height = static_cast<png_uint_32>(image.height);
  p.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&p, path.c_str(), 0, image.rgb.data(), 0, nullptr)) {
    const std::string msg = p.message;
    png_image_free(&p);
    throw std::runtime_error(path + ": PNG write failed: " + msg);
  }
}

RgbImage read_png_rgb(const std::string& path) {
  png_image p{};
  p.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&p, path.c_str())) {
    throw std::runtime_error(path + ": cannot read PNG: " + std::string(p.message));
  }
  p.format = PNG_FORMAT_RGB;
  RgbImage img;
  img.width = static_cast<int>(p.width);
  img.height = static_cast<int>(p.height);
  img.rgb.resize(PNG_IMAGE_SIZE(p));
  if (!png_image_finish_read(&p, nullptr, img.rgb.data(), 0, nullptr)) {
    const std::string msg = p.message;
    png_image_free(&p);
    throw std::runtime_error(path + ": cannot decode PNG: " + msg);
  }
  return img;
}

SectionInfo write_section_png(const std::string& path, const std::vector<Eigen::Vector3d>& x,
                              const std::vector<double>& r, const std::vector<double>& values,
                              const SectionOptions& o) {
  const std::size_t n = x.size();
  if (r.size() != n || values.size() != n) {
    throw std::runtime_error(path + ": " + std::to_string(n) + " positions, " + std::to_string(r.size()) + " radii, " +
                             std::to_string(values.size()) + " values");
  }
  if (o.width < 32 || o.height < 32) throw std::runtime_error(path + ": image size must be at least 32x32");
  SectionInfo info;
  const int a = static_cast<int>(o.normal);
  info.axis_u = (a + 1) % 3;  // right-handed: (y,z) for x, (z,x) for y, (x,y) for z
  info.axis_v = (a + 2) % 3;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : x) centroid += p;
  if (n) centroid /= static_cast<double>(n);
  info.plane = o.offset_from_centroid ? centroid[a] + o.offset : o.offset;

  // The frame is the whole sample's projection, so every section of a sample shares it.
  double umin = 0, umax = 0, vmin = 0, vmax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = x[i][info.axis_u], v = x[i][info.axis_v];
    if (i == 0) { umin = u - r[i]; umax = u + r[i]; vmin = v - r[i]; vmax = v + r[i]; }
    umin = std::min(umin, u - r[i]); umax = std::max(umax, u + r[i]);
    vmin = std::min(vmin, v - r[i]); vmax = std::max(vmax, v + r[i]);
  }
  std::vector<std::size_t> cut;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(x[i][a] - info.plane) < r[i]) cut.push_back(i);
  }
  info.particles_cut = cut.size();
  double lo = 0.0, hi = 1.0;
  if (!cut.empty()) {
    lo = hi = values[cut.front()];
    for (std::size_t i : cut) { lo = std::min(lo, values[i]); hi = std::max(hi, values[i]); }
  }
  info.value_min = o.value_min.value_or(lo);
  info.value_max = o.value_max.value_or(hi);

  const int margin = 10;
  const int bar_region = o.colour_bar ? std::max(150, o.width / 5) : 0;
  const int side = std::max(1, std::min(o.width - bar_region - 2 * margin, o.height - 2 * margin));
  const double extent = std::max({umax - umin, vmax - vmin, 1e-300});
  info.pixels_per_metre = side / extent;
  info.u0 = 0.5 * (umin + umax);
  info.v0 = 0.5 * (vmin + vmax);
  info.centre_px = margin + 0.5 * side;
  info.centre_py = 0.5 * o.height;

  RgbImage img;
  img.width = o.width;
  img.height = o.height;
  img.rgb.resize(3 * static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height));
  for (std::size_t k = 0; k < img.rgb.size(); k += 3) {
    img.rgb[k] = o.background.r; img.rgb[k + 1] = o.background.g; img.rgb[k + 2] = o.background.b;
  }
  Canvas cv{img};
  const double span = info.value_max - info.value_min;
  auto colour_of = [&](double v) { return viridis(span > 0.0 ? (v - info.value_min) / span : 0.5); };
  const Rgb rim{40, 40, 40};
  for (std::size_t i : cut) {
    const double d = x[i][a] - info.plane;
    const double rho = std::sqrt(r[i] * r[i] - d * d) * info.pixels_per_metre;  // disk radius in pixels
    const Eigen::Vector2d c = info.to_pixel(x[i]);
    const Rgb fill = colour_of(values[i]);
    const int i0 = static_cast<int>(std::floor(c.x() - rho)), i1 = static_cast<int>(std::ceil(c.x() + rho));
    const int j0 = static_cast<int>(std::floor(c.y() - rho)), j1 = static_cast<int>(std::ceil(c.y() + rho));
    for (int py = j0; py <= j1; ++py) {
      for (int px = i0; px <= i1; ++px) {
        const double dx = px + 0.5 - c.x(), dy = py + 0.5 - c.y();
        const double q = std::sqrt(dx * dx + dy * dy);
        if (q > rho) continue;
        cv.put(px, py, (o.outline && rho > 3.0 && q > rho - 1.0) ? rim : fill);
      }
    }
  }

  if (o.colour_bar) {
    const int bx = o.width - bar_region + 10, bw = 20;
    const int by0 = margin + 20, by1 = o.height - margin - 20;  // top (max) and bottom (min)
    for (int py = by0; py <= by1; ++py) {
      const Rgb c = viridis(static_cast<double>(by1 - py) / std::max(1, by1 - by0));
      for (int px = bx; px < bx + bw; ++px) cv.put(px, py, c);
    }
    const Rgb ink{0, 0, 0};
    for (int px = bx - 1; px <= bx + bw; ++px) { cv.put(px, by0 - 1, ink); cv.put(px, by1 + 1, ink); }
    for (int py = by0 - 1; py <= by1 + 1; ++py) { cv.put(bx - 1, py, ink); cv.put(bx + bw, py, ink); }
    // ticks at both ends with their values
    for (int px = bx + bw; px < bx + bw + 5; ++px) { cv.put(px, by0, ink); cv.put(px, by1, ink); }
    const int scale = o.width >= 400 ? 2 : 1;
    cv.text(bx + bw + 7, by0 - 7 * scale / 2, tick_label(info.value_max), scale, ink);
    cv.text(bx + bw + 7, by1 - 7 * scale / 2, tick_label(info.value_min), scale, ink);
  }
  write_png_rgb(path, img);
  return info;
}

}  // namespace powdem::io
