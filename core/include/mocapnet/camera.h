// The pinhole camera that links 2D keypoints to the 3D armature.
//
// Frames: the world is the BVH frame (Y up). The camera sits at the world
// origin looking along world +Z, image x to the right and image y down, so a
// world point (X, Y, Z) has camera coordinates (-X, -Y, Z). An armature at
// zero root rotation faces +Z, i.e. away from the camera: its back is seen.
//
// Thread safety: a plain value.
#pragma once

#include <Eigen/Core>

#include "mocapnet/status.h"

namespace mocapnet {

// The largest frame side, pixels, a camera (and so a command line or a request) accepts.
inline constexpr int kMaxFrameSide = 65536;

struct Camera {
  int width = 1920;   // pixels
  int height = 1080;  // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;

  // The intrinsics for a frame of width x height seen through a lens of
  // `fov_degrees` across the longer side: principal point at the centre,
  // fx = fy = max(W, H) / (2 tan(fov / 2)). The default 60 degrees gives, for
  // 1920 x 1080, fx = fy = 1662.77, cx = 960, cy = 540. This is the one place
  // the camera defaults live.
  static Camera ForFrame(int width, int height, double fov_degrees = kDefaultFovDegrees);
  static constexpr double kDefaultFovDegrees = 60.0;
  // Lenses accepted from outside (command lines, requests): (0, 180) degrees
  // exclusive, bounded away from both ends so the focal length stays finite
  // and positive.
  static constexpr double kMinFovDegrees = 1.0, kMaxFovDegrees = 179.0;

  // The field of view across the longer side, degrees (the inverse of
  // ForFrame, from fx for a landscape frame and fy for a portrait one).
  double FovDegrees() const;

  // Cameras from outside values (command lines, requests), checked; the
  // error names the value ("fov 200 is outside [1, 179] degrees").
  // WithFov: ForFrame with that lens. WithFocal: fx = fy = `focal` pixels,
  // principal point at the centre. WithIntrinsics: all four given, the
  // principal point anywhere within the frame.
  static Result<Camera> WithFov(int width, int height, double fov_degrees);
  static Result<Camera> WithFocal(int width, int height, double focal);
  static Result<Camera> WithIntrinsics(int width, int height, double fx, double fy, double cx, double cy);

  // Sizes positive and at most kMaxFrameSide, focal lengths positive, all finite.
  Status Validate() const;

  // Pixel position of a point in camera coordinates (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& camera_point) const {
    return {fx * camera_point.x() / camera_point.z() + cx, fy * camera_point.y() / camera_point.z() + cy};
  }
  // X = (x - cx) d / fx, Y = (y - cy) d / fy, Z = d.
  Eigen::Vector3d BackProject(double x, double y, double depth) const {
    return {(x - cx) * depth / fx, (y - cy) * depth / fy, depth};
  }
  bool InFrame(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= 0 && pixel.x() <= width && pixel.y() >= 0 && pixel.y() <= height;
  }
};

inline Eigen::Vector3d WorldToCamera(const Eigen::Vector3d& w) { return {-w.x(), -w.y(), w.z()}; }
inline Eigen::Vector3d CameraToWorld(const Eigen::Vector3d& c) { return {-c.x(), -c.y(), c.z()}; }

}  // namespace mocapnet
