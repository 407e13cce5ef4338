#include "mocapnet/models_folder.h"

#include <cstdlib>
#include <system_error>

namespace mocapnet {

namespace fs = std::filesystem;

bool HoldsModel(const fs::path& folder) {
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("lambda-", 0) == 0 && fs::is_regular_file(it->path() / "manifest.json", ec)) return true;
  }
  return false;
}

std::string ChooseModelsFolder(const ModelsFolderPlaces& places) {
  if (!places.env.empty()) return places.env;
  if (const fs::path here = places.working / "models"; HoldsModel(here)) return here.string();
  if (!places.executable.empty()) {
    const fs::path installed = places.executable.parent_path().parent_path() / "models";
    if (HoldsModel(installed)) return installed.string();
  }
  return places.source.string();
}

std::string DefaultModelsFolder() {
  ModelsFolderPlaces places;
  if (const char* env = std::getenv(kModelsFolderEnv)) places.env = env;
  std::error_code ec;
  places.executable = fs::read_symlink("/proc/self/exe", ec);
  if (ec) places.executable.clear();
  places.source = fs::path(MOCAPNET_SOURCE_DIR) / "models";
  return ChooseModelsFolder(places);
}

}  // namespace mocapnet
