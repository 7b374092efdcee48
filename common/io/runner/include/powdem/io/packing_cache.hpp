#pragma once
// Prepared packings cached on disk by a key of their parameters, so that replicas and
// workers reuse a packing instead of rebuilding it.
#include <string>
#include "powdem/scene/packing.hpp"

namespace powdem::io {

// The cache folder: `dir` if not empty, else $POWDEM_CACHE, else $XDG_CACHE_HOME/powdem,
// else $HOME/.cache/powdem, else ./.powdem-cache.
std::string cache_folder(const std::string& dir = {});

// Loads the packing of `spec` from the cache, or makes it and stores it (written to a
// temporary file and renamed, so concurrent workers never read half a file).
// `made` is set to true if it had to be generated.
scene::Packing load_or_make_packing(const scene::PackingSpec& spec, const std::string& dir, bool* made = nullptr);

}  // namespace powdem::io
