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

void AddCameraMountOptions(Args* args) {
  args->Option("--camera-pitch", 1, "0", "the camera looks down by this many degrees at the floor (with --camera-height;\n"
               "                          the motion stands on the floor in front of it)")
      .Option("--camera-roll", 1, "0", "the camera is rolled by this many degrees about its viewing axis")
      .Option("--camera-height", 1, "1500", "the camera's height above the floor, mm");
}

Result<std::optional<CameraMount>> ReadCameraMount(const Args& args) {
  if (!args.Has("--camera-pitch") && !args.Has("--camera-roll") && !args.Has("--camera-height")) {
    return std::optional<CameraMount>();
  }
  Result<double> pitch = args.Number("--camera-pitch", -89, 89), roll = args.Number("--camera-roll", -89, 89),
                 height = args.Number("--camera-height", 0, 100000);
  for (const Status& s : {pitch.status(), roll.status(), height.status()}) MOCAPNET_RETURN_IF_ERROR(s);
  return std::optional<CameraMount>(CameraMount{*pitch, *roll, *height});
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
