#include "viewer_files.h"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace mocapnet::server {

namespace {

namespace fs = std::filesystem;

const char* ContentType(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  return "application/octet-stream";
}

}  // namespace

bool IsLoopbackAddress(const std::string& host_port) {
  const std::string host = host_port.substr(0, host_port.rfind(':'));
  return host.starts_with("127.") || host == "localhost" || host == "[::1]" || host == "::1";
}

void ViewerFiles::Load(const std::string& mode, const std::string& dir, const std::string& http) {
  enabled_ = mode == "on" || (mode == "auto" && IsLoopbackAddress(http));
  dir_ = dir;
  files_.clear();
  if (!enabled_) return;
  std::error_code ec;
  if (dir.empty() || !fs::exists(fs::path(dir) / "index.html", ec)) {
    why_missing_ = (dir.empty() ? std::string("no viewer folder was given") : dir + "/index.html does not exist");
    return;
  }
  std::map<std::string, File> found;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    if (static_cast<int>(found.size()) >= kMaxFiles || e.file_size(ec) > kMaxFileBytes) {
      why_missing_ = dir + " holds more than a viewer build (" + std::to_string(kMaxFiles) + " files of at most " +
                     std::to_string(kMaxFileBytes >> 20) + " MiB)";
      return;
    }
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    found[fs::relative(e.path(), dir, ec).generic_string()] = File{text.str(), ContentType(e.path())};
  }
  files_ = std::move(found);
}

Reply ViewerFiles::Get(const std::string& name) const {
  if (!enabled_) {
    return ErrorReply(404, "not_found",
                      "the viewer is off (--viewer off; by default it is on only when --http is a loopback address)");
  }
  if (files_.empty()) {
    return ErrorReply(503, "viewer_not_built",
                      "the viewer was not built: " + why_missing_ +
                          " (run bash scripts/install-deps.sh, which runs npm ci in viewer/, then bash scripts/build.sh)");
  }
  const auto it = files_.find(name.empty() ? "index.html" : name);
  if (it == files_.end()) return ErrorReply(404, "not_found", "the viewer has no file " + name.substr(0, 200));
  Reply r;
  r.file = it->second.content;
  r.content_type = it->second.type;
  return r;
}

}  // namespace mocapnet::server
