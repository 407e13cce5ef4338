#include "mocapnet/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <string>

namespace mocapnet {

Camera Camera::ForFrame(int width, int height, double fov_degrees) {
  Camera c;
  c.width = width;
  c.height = height;
  const double f = std::max(width, height) / (2.0 * std::tan(0.5 * fov_degrees * M_PI / 180.0));
  c.fx = c.fy = f;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  return c;
}

double Camera::FovDegrees() const {
  const double f = width >= height ? fx : fy;
  return 2.0 * std::atan(0.5 * std::max(width, height) / f) * 180.0 / M_PI;
}

namespace {
std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}
}  // namespace

Result<Camera> Camera::WithFov(int width, int height, double fov_degrees) {
  if (!(fov_degrees >= kMinFovDegrees && fov_degrees <= kMaxFovDegrees)) {
    return Status::InvalidArgument("fov " + Number(fov_degrees) + " is outside [" + Number(kMinFovDegrees) + ", " +
                                   Number(kMaxFovDegrees) + "] degrees");
  }
  const Camera c = ForFrame(width, height, fov_degrees);
  MOCAPNET_RETURN_IF_ERROR(c.Validate());
  return c;
}

Result<Camera> Camera::WithFocal(int width, int height, double focal) {
  return WithIntrinsics(width, height, focal, focal, width / 2.0, height / 2.0);
}

Result<Camera> Camera::WithIntrinsics(int width, int height, double fx, double fy, double cx, double cy) {
  for (const auto& [name, v] : {std::pair{"fx", fx}, std::pair{"fy", fy}}) {
    // Below 1 pixel or above 1e6 pixels no lens images a person.
    if (!(v >= 1.0 && v <= 1e6)) {
      return Status::InvalidArgument(std::string(name) + " " + Number(v) + " is outside [1, 1e+06] pixels");
    }
  }
  if (!(cx >= 0 && cx <= width)) {
    return Status::InvalidArgument("cx " + Number(cx) + " is outside the frame [0, " + std::to_string(width) + "]");
  }
  if (!(cy >= 0 && cy <= height)) {
    return Status::InvalidArgument("cy " + Number(cy) + " is outside the frame [0, " + std::to_string(height) + "]");
  }
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  MOCAPNET_RETURN_IF_ERROR(c.Validate());
  return c;
}

Status Camera::Validate() const {
  if (width <= 0 || height <= 0 || width > kMaxFrameSide || height > kMaxFrameSide) {
    return Status::InvalidArgument("frame size must be 1.." + std::to_string(kMaxFrameSide) + " pixels on each side, got " +
                                   std::to_string(width) + " x " + std::to_string(height));
  }
  for (double v : {fx, fy, cx, cy}) {
    if (!std::isfinite(v)) return Status::InvalidArgument("camera intrinsics must be finite");
  }
  if (fx <= 0 || fy <= 0) return Status::InvalidArgument("camera focal lengths must be positive");
  return Status::Ok();
}

}  // namespace mocapnet
