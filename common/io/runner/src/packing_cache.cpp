#include "powdem/io/packing_cache.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include "powdem/io/sample_file.hpp"

namespace powdem::io {

namespace fs = std::filesystem;

std::string cache_folder(const std::string& dir) {
  if (!dir.empty()) return dir;
  if (const char* c = std::getenv("POWDEM_CACHE"); c && *c) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/powdem";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/powdem";
  return ".powdem-cache";
}

namespace {
double meta_number(const SampleFile& f, const std::string& key, const std::string& path) {
  const auto v = f.meta_value(key);
  if (!v) throw std::runtime_error(path + ": packing cache entry lacks '" + key + "'");
  return std::stod(*v);
}
}  // namespace

scene::Packing load_or_make_packing(const scene::PackingSpec& spec, const std::string& dir, bool* made) {
  const std::string folder = cache_folder(dir);
  const std::string path = folder + "/" + scene::packing_key(spec) + ".sample";
  if (made) *made = false;
  if (fs::exists(path)) {
    const SampleFile f = load_sample(path);
    scene::Packing p;
    p.x = f.x;
    p.r = f.r;
    p.L = meta_number(f, "L", path);
    p.fraction = meta_number(f, "fraction", path);
    p.coordination = meta_number(f, "coordination", path);
    p.max_overlap = meta_number(f, "max_overlap", path);
    p.steps = static_cast<long long>(meta_number(f, "steps", path));
    p.seconds = meta_number(f, "seconds", path);
    if (int(p.x.size()) != spec.particles)
      throw std::runtime_error(path + ": holds " + std::to_string(p.x.size()) + " particles, expected " +
                               std::to_string(spec.particles));
    return p;
  }
  scene::Packing p = scene::make_packing(spec);
  if (made) *made = true;
  std::error_code ec;
  fs::create_directories(folder, ec);
  SampleFile f;
  f.x = p.x;
  f.r = p.r;
  for (std::size_t i = 0; i < p.x.size(); ++i) f.id.push_back(i);
  auto num = [](double v) { char b[64]; std::snprintf(b, sizeof b, "%.17g", v); return std::string(b); };
  f.meta = {{"kind", "periodic-packing"}, {"scale", "unit-mean-diameter"}, {"key", scene::packing_key(spec)},
            {"L", num(p.L)}, {"fraction", num(p.fraction)}, {"coordination", num(p.coordination)},
            {"max_overlap", num(p.max_overlap)}, {"steps", std::to_string(p.steps)}, {"seconds", num(p.seconds)}};
  try {
    save_sample(path, f);  // a temporary renamed into place: concurrent workers never read half a file
  } catch (const std::exception& e) {
    // A read-only cache is not an error (the packing is in memory), but say so.
    std::fprintf(stderr, "powdem: packing not cached: %s\n", e.what());
  }
  return p;
}

}  // namespace powdem::io
