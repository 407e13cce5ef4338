// Options every command that reads keypoints shares (mocapnet convert,
// keypoints, eval, synth and mocapnet-client): how coordinates are read and
// which lens the video was filmed with.
//
//   --coordinates auto|normalized|pixels  (keypoint_io.h: the auto rule)
//   --fov DEGREES   field of view across the longer side (default 60)
//   --focal PX      instead of --fov: fx = fy = PX, principal point at the centre
//
// The camera changes how pixels become the network's input (u = (x - cx) /
// fx, keypoints.h) and, through the decoded root (pose_model.h: x/z, y/z and
// 1000/z relative to the hip's u, v), where the root is placed: the person's
// size in u, v units sets the depth, so a wider lens (smaller fx) for the
// same pixels puts the root nearer the camera.
//
// Thread safety: pure functions.
#pragma once

#include <string>

#include "args.h"
#include <optional>

#include "mocapnet/camera.h"
#include "mocapnet/floor.h"
#include "mocapnet/keypoints.h"

namespace mocapnet::tools {

void AddCoordinatesOption(Args* args);
Result<Coordinates> ReadCoordinatesOption(const Args& args);

// --fov, and with `focal` also --focal (the two exclude each other).
void AddCameraOptions(Args* args, bool focal);
// The camera for a width x height frame; errors name the option.
Result<Camera> ReadCameraOptions(const Args& args, int width, int height);
// --camera-pitch, --camera-roll, --camera-height (synth, eval): a camera
// mounted above a floor (mocapnet/floor.h). ReadCameraMount gives nullopt
// when none of them is given; errors name the option.
void AddCameraMountOptions(Args* args);
Result<std::optional<CameraMount>> ReadCameraMount(const Args& args);

// "60 deg fov (fx 1662.8)", for summaries.
std::string DescribeCamera(const Camera& camera);

}  // namespace mocapnet::tools
