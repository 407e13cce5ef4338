// Remote streaming sessions: the frames a client sends, the requests of
// the session operations and the rows the server answers.
//
// A SentFrame is what one input frame becomes on the wire: every person
// of the frame in pixels (none: no person), with the detector's identity,
// so the server tracks them and picks the main performer exactly as
// `mocapnet convert` does with the same file. ReadFramesToSend reads a
// keypoint file or folder with the project's readers and maps every person
// through the sequence path's MapPeopleJob (mocapnet/multi_person.h), as
// `mocapnet convert` does, so bad input (a frame of more people than
// kMaxPeoplePerFrame too, which the server refuses) fails before anything
// is sent and with the same message.
//
// Thread safety: pure functions and plain values.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocapnet/armature.h"
#include "mocapnet/bvh.h"
#include "mocapnet/client/connection.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/proportions.h"

namespace mocapnet::client {

using SentFrame = std::vector<DetectedPerson>;  // the frame's people; empty: no person in the frame

struct FrameSource {
  std::string path;  // OpenPose JSON file or folder, MMPose predictions JSON, or MocapNET CSV
  int width = 0, height = 0;
  float threshold = keypoints::kDefaultConfidenceThreshold;
  Coordinates coordinates = Coordinates::kAuto;  // how the file gives x and y (keypoint_io.h)
  Camera camera = Camera::ForFrame(width, height);  // checks the frames; sent to the server
};
Result<std::vector<SentFrame>> ReadFramesToSend(const FrameSource& source);

// Up to `count` (at most 256) frames of the procedural walk rendered without
// noise by the training generator with the default camera of a 1920 x 1080
// frame, the fixture of client/tools/walk_fixture.cpp, shown by the default
// camera of a width x height frame (the same normalized points; a frame in
// which a visible point leaves a narrower image is skipped): input for load
// tests that have no file. Empty if no frame fits.
std::vector<SentFrame> GeneratedWalkFrames(int count, int width, int height);

struct SessionSettings {
  int width = 0, height = 0;
  double fps = 30;
  std::optional<double> lambda = std::nullopt;   // the server's default when absent
  std::optional<float> threshold = std::nullopt;  // the server's default (0.1) when absent
  std::string filter = "";   // temporal filter (off, causal, offline); "" the server's default (causal)
  std::optional<Camera> camera = std::nullopt;   // sent as "camera" {fx, fy, cx, cy}; the server's default (60 deg) when absent
  bool refine = false;              // fit the pose to the keypoints (mocapnet/refine.h); off is the server's default
  int refine_iterations = 0;        // with refine: at most this many iterations; 0 the server's default
  bool floor = false;               // the motion upright on its floor (mocapnet/floor.h); off is the server's default
  // With refine: the segment lengths of the refinement's kinematics: "auto"
  // (estimated by the server from the whole sequence), or the factors; none: off, the server's default.
  bool estimate_proportions = false;
  std::optional<BodyProportions> proportions = std::nullopt;
};

// The request bodies. A frame of one person without a detector identity
// is sent as {"body": ...}, any other as {"people": [...]} (proto/openapi.yaml).
nlohmann::json FramesJson(std::span<const SentFrame> frames);
// A request's "camera": {fx, fy, cx, cy} in pixels.
nlohmann::json CameraJson(const Camera& camera);
Request EstimateRequest(int width, int height, std::optional<double> lambda, std::span<const SentFrame> frames);
Request OpenSessionRequest(const SessionSettings& settings);
// A numbered append of `frames`, the first of which is frame `first_frame` of the session.
Request AppendRequest(const std::string& session, int first_frame, std::span<const SentFrame> frames);

// One frame of an append reply.
enum class RowKind { kEstimated, kNoPerson, kTooFewPoints };
struct AnsweredFrame {
  RowKind kind = RowKind::kEstimated;
  std::array<double, canonical::kChannelCount> row{};  // for kEstimated
};
// The frames of an append reply, checked against what was sent.
Result<std::vector<AnsweredFrame>> ParseAppendReply(const Reply& reply, int first_frame, int count);

// A session on the server (session.open), the id it answered.
Result<std::string> OpenSession(Connection& connection, const SessionSettings& settings);
// The session's complete BVH text (session.bvh).
Result<std::string> FetchSessionBvh(Connection& connection, const std::string& session);
Status CloseSession(Connection& connection, const std::string& session);

// The motion the server would write for these answered frames (rows as the
// server rounds them), assembled as MotionAssembler does: what a client
// keeps when the server is lost.
Motion AssembleAnswered(std::span<const AnsweredFrame> frames, double fps);

}  // namespace mocapnet::client
