// Reading service requests: typed fields and keypoint frames from JSON.
//
// A request is a JSON object. Frames come as "frames": [frame, ...] or
// "frame": frame, where a frame is either
//   * a person: {"body": [x, y, c, ...], "left_hand": [...], "right_hand": [...]}
//     in pixels, the body format following from its value count (75 BODY25,
//     54 COCO-18, 51 COCO-17, 171 internal; keypoint_json.h), hands optional;
//   * several people: {"people": [person, ...]}, each person either as
//     above ({"body": ...}) or as OpenPose writes it ({"pose_keypoints_2d":
//     ..., "hand_left_keypoints_2d": ..., "hand_right_keypoints_2d": ...}),
//     each with an optional "person_id" (the detector's identity, an integer
//     or OpenPose's [id]; -1: none); so an OpenPose document is a frame as
//     it stands. No people means no person in that frame; at most
//     kMaxPeoplePerFrame people (mocapnet/tracking.h; more: 400
//     invalid_keypoints).
// ParseFrames keeps the main person of each frame (SelectMainPerson, frame
// by frame: the stateless estimate); ParseDetections keeps everyone, for
// the tracker (tracked_motion.h).
// An optional "format" (a KeypointFormatName: "body25", "coco18", "coco17",
// "internal", "halpe26", "coco-wholebody", "mediapipe33") makes the service
// check that every frame's body has that format.
// An optional "coordinates" ("auto" default, "normalized", "pixels") says how
// x and y are given; auto applies the rule of keypoints.h
// (ResolveCoordinates) to all the frames of the request at once.
// An optional "camera" gives the lens: {"fov": degrees across the longer
// side} or {"fx", "fy", "cx", "cy"} in pixels (all four); absent, the
// default 60 degree camera of the frame (camera.h).
// Errors name the field and the frame: "frames[3] body[7] is a string,
// expected a number".
//
// Thread safety: pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mocapnet/camera.h"
#include "mocapnet/keypoint_json.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/multi_person.h"
#include "mocapnet/status.h"
#include "mocapnet/refine.h"
#include "mocapnet/temporal.h"

namespace mocapnet::server {

using nlohmann::json;

inline constexpr PersonFields kRequestPersonFields{"body", "left_hand", "right_hand"};

// A number field within [lo, hi]; `fallback` when absent (required if none).
Result<double> NumberField(const json& request, const char* name, double lo, double hi,
                           std::optional<double> fallback = std::nullopt);
// A whole-number field within [lo, hi].
Result<int> IntegerField(const json& request, const char* name, long lo, long hi,
                         std::optional<int> fallback = std::nullopt);

// The frame values of a request ("frames" or "frame"), unparsed.
Result<std::vector<const json*>> FrameValues(const json& request);

struct ParsedFrames {
  std::vector<Keypoints2D> points;  // the frames that show a person
  std::vector<int> source;          // per frame: index into points, or -1 (no person)
  int frames() const { return static_cast<int>(source.size()); }
};

struct FrameReading {
  std::optional<KeypointFormat> format;
  Coordinates coordinates = Coordinates::kAuto;
  Camera camera;
  float threshold = keypoints::kDefaultConfidenceThreshold;
};

Result<ParsedFrames> ParseFrames(const std::vector<const json*>& frames, const FrameReading& reading);

// Every person of every frame, internal format, in the order given
// (mocapnet/multi_person.h, MapPeopleJob), and each frame's stateless choice
// (ParseFrames is SelectedPeople(ParseDetections(...))).
struct DetectionFrames : PeopleFrames {
  std::vector<int> selected;  // [frame]: SelectMainPerson's detection, or -1
};
// Errors name the frame and, for frames of several people, the person
// ("frames[3] person 1 body point 7 (lwrist) x is NaN").
Result<DetectionFrames> ParseDetections(const std::vector<const json*>& frames, const FrameReading& reading);
// The selected person of each frame.
ParsedFrames SelectedPeople(const DetectionFrames& frames);

// Who a session or conversion follows: the main performer (tracked, the
// single-person output of `mocapnet convert`) or every tracked person.
enum class PeopleMode { kMain, kAll };
const char* PeopleModeName(PeopleMode mode);  // "main", "all"
// The optional "people" field: "main" (default) or "all".
Result<PeopleMode> PeopleField(const json& request);
// A person id (a track id, tracking.h): a JSON integer, or a string of
// decimal digits (an HTTP query parameter), in [0, kMaxPersonId]. `name`
// names it in errors ("person").
inline constexpr int kMaxPersonId = 1000000000;
Result<int> PersonIdValue(const json& value, const std::string& name);

// The optional "temporal" object: {"filter": "causal", "filter.min_cutoff":
// 1.0, "hysteresis.degrees": 15, ...} (field names of mocapnet/temporal.h);
// unset fields keep `defaults`. Errors name the field.
Result<TemporalOptions> TemporalField(const json& request, const TemporalOptions& defaults);
// The options as that object, every field set.
json TemporalJson(const TemporalOptions& options);

// The optional "refine" field (mocapnet/refine.h): true / false (or "on" /
// "off") for the default settings, or an object of the RefineOptions
// fields without their "refine." prefix: {"enabled": true, "iterations": 5,
// "loss": "cauchy", "loss_scale": 10, "prior": 1, "position_prior": 0.05,
// "temporal": 1}. Unset fields keep their defaults; absent: off. Errors name
// the field.
Result<RefineOptions> RefineField(const json& request);
// The options as that object, every field set.
json RefineJson(const RefineOptions& options);

// The optional "proportions" field (mocapnet/proportions.h): the
// performer's segment lengths for the refinement's kinematics (the BVH stays
// on the canonical armature). "off" (the default: the armature's own),
// "auto" (estimated from the request's frames, as `mocapnet convert
// --proportions auto`; /v1/bvh only, see server/README.md), or an array of
// the kProportionSegments factors in proportions.h's order (spine, neck,
// shoulder_width, upper_arm, forearm, hip_width, thigh, shin), each in
// [kMinProportion, kMaxProportion]. Anything but "off" needs the refinement
// on (`refine_enabled`). Errors name the field and the value.
struct ProportionsRequest {
  bool estimate = false;  // "auto"
  BodyProportions given;  // canonical unless a list was given
  // "auto", "off" or the factors' text form (FormatBodyProportions), as convert's summary.
  std::string Describe() const;
};
Result<ProportionsRequest> ProportionsField(const json& request, bool refine_enabled);
// What ProportionsField reads back as `asked`: "auto", "off" or the factors.
json ProportionsJson(const ProportionsRequest& asked);

// The optional "floor" field (mocapnet/floor.h) of /v1/bvh and session
// opens: true / false (or "on" / "off"); absent: `absent`. Errors name the
// field.
Result<bool> FloorField(const json& request, bool absent);

// The optional "format" field.
Result<std::optional<KeypointFormat>> FormatField(const json& request);
// The optional "coordinates" field.
Result<Coordinates> CoordinatesField(const json& request);
// The optional "camera" field for a width x height frame; errors name the
// field ("camera.fov 200 is outside [1, 179] degrees").
Result<Camera> CameraField(const json& request, int width, int height);

}  // namespace mocapnet::server
