#include "input_options.h"

#include <cstdio>

namespace mocapnet::tools {

void AddCoordinatesOption(Args* args) {
  args->Option("--coordinates", 1, "auto",
               "auto, normalized ([0, 1] of the frame) or pixels; auto: normalized when every x and y\n"
               "                          of the input lies in [-1, 2], else pixels");
}

Result<Coordinates> ReadCoordinatesOption(const Args& args) {
  Coordinates c;
  const std::string value = args.Get("--coordinates");
  if (!ParseCoordinates(value, &c)) {
    return Status::InvalidArgument("--coordinates: expected auto, normalized or pixels, got '" + value.substr(0, 40) + "'");
  }
  return c;
}

void AddCameraOptions(Args* args, bool focal) {
  args->Option("--fov", 1, "60", "the lens: field of view across the longer side of the frame, degrees");
  if (focal) args->Option("--focal", 1, "", "instead of --fov: focal length in pixels (fx = fy)");
}

Result<Camera> ReadCameraOptions(const Args& args, int width, int height) {
  if (args.Has("--focal")) {
    if (args.Has("--fov")) return Status::InvalidArgument("give either --fov or --focal, not both");
    Result<double> focal = args.Number("--focal", -1e300, 1e300);
    if (!focal.ok()) return focal.status();
    Result<Camera> camera = Camera::WithFocal(width, height, *focal);
    if (!camera.ok()) return camera.status().WithContext("--focal");
    return camera;
  }
  Result<double> fov = args.Number("--fov", -1e300, 1e300);
  if (!fov.ok()) return fov.status();
  Result<Camera> camera = Camera::WithFov(width, height, *fov);
  if (!camera.ok()) return camera.status().WithContext("--fov");
  return camera;
}

std::string DescribeCamera(const Camera& camera) {
  char text[96];
  std::snprintf(text, sizeof text, "%.3g deg fov (fx %.1f, fy %.1f)", camera.FovDegrees(), camera.fx, camera.fy);
  return text;
}

}  // namespace mocapnet::tools
