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

struct Camera {
  int width = 1920;   // pixels
  int height = 1080;  // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;

  // The default intrinsics for a frame of width x height: principal point at
  // the centre and a 60 degree field of view across the longer side,
  // fx = fy = max(W, H) / (2 tan 30 deg). For 1920 x 1080: fx = fy = 1662.77,
  // cx = 960, cy = 540. This is the one place the camera defaults live.
  static Camera ForFrame(int width, int height);

  // Sizes positive and at most 65536, focal lengths positive, all finite.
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
