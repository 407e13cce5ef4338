// Reading 2D keypoint files of any supported format, in pixels.
//
// This header is the entry point (ReadKeypoints dispatches on the path) and
// holds the coordinate rule; each format is its own unit: openpose_json.h
// (OpenPose files and folders, and the writer; names in openpose_names.h),
// mmpose_json.h, keypoint_csv.h (MocapNET CSV), on the JSON forms of
// keypoint_json.h.
//
// Supported inputs:
//   * one OpenPose JSON file: {"people": [{"pose_keypoints_2d": [...],
//     "hand_left_keypoints_2d": [...], "hand_right_keypoints_2d": [...]}]};
//     the body format follows from the value count (75 -> BODY25,
//     54 -> COCO-18, 51 -> COCO-17, 171 -> internal, 78 -> Halpe-26,
//     399 -> COCO-WholeBody, 99 -> MediaPipe-33); empty or missing hand
//     arrays mean no hands; an empty "people" list is a frame with no person.
//   * a directory of OpenPose per-frame files "<name>_<frame>_keypoints.json",
//     ordered by the frame number in their names (the last run of digits
//     before "_keypoints"); other files are ignored; no matching file is an
//     error.
//   * an MMPose inferencer predictions file (.json whose top level is a
//     list; https://mmpose.readthedocs.io/en/latest/user_guides/inference.html,
//     "Save predictions"): for a video, [{"frame_id": n, "instances": [...]}]
//     (frame_id optional, else the position), for an image, the list of its
//     instances; an instance is {"keypoints": [[x, y], ...],
//     "keypoint_scores": [...]} with the format following from the point
//     count (17 COCO-17, 26 Halpe-26, 133 COCO-WholeBody, 33 MediaPipe-33,
//     or any other of keypoints.h); scores above 1 count as 1.
//   * a MocapNET CSV file: a header row whose columns are found by name
//     (frameNumber, skeletonID, totalSkeletons optional), then one row per
//     frame (and skeleton); other columns, e.g. face or bkg, are ignored.
//     Either MocapNET 1's names, 2DX_<name>,2DY_<name>,visible_<name>
//     triplets for the BODY25 names as MocapNET spells them and optionally
//     its hand columns, or MocapNET 2's, 2D_X_<joint>,2D_Y_<joint>,
//     2D_vis_<joint> triplets over the joints of its BVH armature (hands
//     optional), read as the internal format (mapping in keypoint_csv.cpp,
//     kMocapNetJointNames). As MocapNET's OpenPose converter writes them,
//     "head" is the nose only in rows where the two eyes are not both
//     visible (else it is the eyes' or ears' midpoint: not visible), and a
//     foot's end site is its big toe only where it differs from the ankle.
// Coordinates: every reader returns pixels. Under Coordinates::kAuto the
// rule of ResolveCoordinates (keypoints.h) decides, once for the whole input
// (all files of a directory, all rows of a CSV): normalized when every x and
// y lies in [-1, 2], pixels otherwise; normalized values are multiplied by
// the frame's width and height. MocapNET's CSVs are normalized by
// convention and stay normalized with their out-of-frame points; an
// explicit kNormalized or kPixels overrides the rule.
// Every error names the file, and the frame/row, person and field concerned.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/keypoints.h"
#include "mocapnet/status.h"

namespace mocapnet {

struct KeypointFrame {
  int frame_number = 0;
  std::vector<DetectedPerson> people;  // may be empty: no person in this frame
};

struct ReadOptions {
  int width = 0, height = 0;  // frame size in pixels, positive: scales normalized coordinates
  Coordinates coordinates = Coordinates::kAuto;
};

// A whole input in pixels, and how its coordinates were read (never kAuto).
struct KeypointInput {
  std::vector<KeypointFrame> frames;
  Coordinates coordinates = Coordinates::kPixels;
};

// Applies the coordinate rule to `frames` (read as written) and returns what
// was used.
Coordinates ToPixels(const ReadOptions& options, std::vector<KeypointFrame>* frames);

Result<KeypointInput> ParseMocapNetCsv(std::string_view text, const std::string& source, const ReadOptions& options);
// One .json file's text: an OpenPose document (an object; the frame number
// from `source`'s name as for directories) or MMPose predictions (a list).
Result<KeypointInput> ParseKeypointJson(std::string_view text, const std::string& source, const ReadOptions& options);

// Dispatches on the path: a directory, a .json file or a .csv file.
Result<KeypointInput> ReadKeypoints(const std::string& path, const ReadOptions& options);

// The person a single-person pipeline should follow: the one with the most
// confident visible body points (ties: the first). -1 if there is none.
int SelectMainPerson(const KeypointFrame& frame);

}  // namespace mocapnet
