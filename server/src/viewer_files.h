// ViewerFiles: the browser viewer's static files (viewer/, built by
// scripts/build-viewer.sh into a folder beside the binary), served at
// GET /viewer and /viewer/<file>.
//
// The folder is read once, at start, into memory (a few hundred KB): a
// request can only name a file that was there, so no path from a client
// ever reaches the file system. States, each with its own reply:
//   off        --viewer off (or auto on a non-loopback address): 404 not_found saying so;
//   not built  the folder or its index.html is missing (node_modules absent
//              at build time): 503 viewer_not_built naming the folder and the fix;
//   on         the files, with their content type; an unknown name 404 not_found.
//
// Thread safety: Load once, then Get from any thread (read-only).
#pragma once

#include <map>
#include <string>

#include "service.h"

namespace mocapnet::server {

// Whether an HTTP address (HOST:PORT) binds to loopback only: 127.0.0.0/8,
// localhost or ::1.
bool IsLoopbackAddress(const std::string& host_port);

class ViewerFiles {
 public:
  // `mode` is ServerOptions::viewer ("on", "off", "auto"); `http` the bound address.
  void Load(const std::string& mode, const std::string& dir, const std::string& http);

  // The file at `name` ("" or "index.html" for the page).
  Reply Get(const std::string& name) const;
  bool enabled() const { return enabled_; }
  bool built() const { return !files_.empty(); }

  // Files larger than this, or more of them, are not a viewer build.
  static constexpr size_t kMaxFileBytes = 16 << 20;
  static constexpr int kMaxFiles = 64;

 private:
  struct File {
    std::string content, type;
  };
  bool enabled_ = false;
  std::string dir_, why_missing_;
  std::map<std::string, File> files_;
};

}  // namespace mocapnet::server
