#include "mocapnet/camera.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace mocapnet {

Camera Camera::ForFrame(int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  const double f = std::max(width, height) / (2.0 * std::tan(30.0 * M_PI / 180.0));
  c.fx = c.fy = f;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  return c;
}

Status Camera::Validate() const {
  if (width <= 0 || height <= 0 || width > 65536 || height > 65536) {
    return Status::InvalidArgument("frame size must be 1..65536 pixels on each side, got " +
                                   std::to_string(width) + " x " + std::to_string(height));
  }
  for (double v : {fx, fy, cx, cy}) {
    if (!std::isfinite(v)) return Status::InvalidArgument("camera intrinsics must be finite");
  }
  if (fx <= 0 || fy <= 0) return Status::InvalidArgument("camera focal lengths must be positive");
  return Status::Ok();
}

}  // namespace mocapnet
