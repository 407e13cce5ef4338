#include "mocapnet/client/session.h"

#include "mocapnet/multi_person.h"
#include "mocapnet/sequence.h"

namespace mocapnet::client {

using nlohmann::json;

Result<std::vector<SentFrame>> ReadFramesToSend(const FrameSource& source) {
  Result<KeypointInput> input = ReadKeypoints(source.path, {source.width, source.height, source.coordinates});
  if (!input.ok()) return input.status();
  if (input->frames.empty()) return Status::InvalidArgument(source.path + ": no frames");
  // Checked as `mocapnet convert` maps them; the server maps them again.
  Result<PeopleFrames> checked = MapPeopleJob{input->frames, source.camera, source.threshold, source.path, {}}.Run();
  if (!checked.ok()) return checked.status();
  std::vector<SentFrame> out;
  out.reserve(input->frames.size());
  for (KeypointFrame& f : input->frames) out.push_back(std::move(f.people));
  return out;
}

namespace {

json PersonJson(const DetectedPerson& p) {
  json person = {{"body", p.body}};
  if (!p.left_hand.empty()) person["left_hand"] = p.left_hand;
  if (!p.right_hand.empty()) person["right_hand"] = p.right_hand;
  if (p.detector_id >= 0) person["person_id"] = p.detector_id;
  return person;
}

}  // namespace

json FramesJson(std::span<const SentFrame> frames) {
  json out = json::array();
  for (const SentFrame& f : frames) {
    if (f.size() == 1 && f.front().detector_id < 0) {
      out.push_back(PersonJson(f.front()));  // the short form of a single person
      continue;
    }
    json people = json::array();
    for (const DetectedPerson& p : f) people.push_back(PersonJson(p));
    out.push_back({{"people", std::move(people)}});
  }
  return out;
}

json CameraJson(const Camera& c) { return {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}}; }

Request EstimateRequest(int width, int height, std::optional<double> lambda, std::span<const SentFrame> frames) {
  json body = {{"width", width}, {"height", height}, {"coordinates", "pixels"}, {"frames", FramesJson(frames)}};
  if (lambda) body["lambda"] = *lambda;
  return MakeRequest("estimate", body);
}

Request OpenSessionRequest(const SessionSettings& s) {
  json body = {{"width", s.width}, {"height", s.height}, {"fps", s.fps}};
  if (s.lambda) body["lambda"] = *s.lambda;
  if (s.threshold) body["threshold"] = *s.threshold;
  if (!s.filter.empty()) body["temporal"] = {{"filter", s.filter}};
  if (s.camera) body["camera"] = CameraJson(*s.camera);
  if (s.refine) {
    body["refine"] = {{"enabled", true}};
    if (s.refine_iterations > 0) body["refine"]["iterations"] = s.refine_iterations;
    if (s.estimate_proportions) body["proportions"] = "auto";
    if (s.proportions) body["proportions"] = s.proportions->factors;
  }
  if (s.floor) body["floor"] = true;
  return MakeRequest("session.open", body);
}

Request AppendRequest(const std::string& session, int first_frame, std::span<const SentFrame> frames) {
  // ReadFramesToSend has already turned the file's coordinates into pixels.
  return MakeRequest("session.append",
                     {{"first_frame", first_frame}, {"coordinates", "pixels"}, {"frames", FramesJson(frames)}}, session);
}

Result<std::vector<AnsweredFrame>> ParseAppendReply(const Reply& reply, int first_frame, int count) {
  const json& body = reply.body;
  const auto bad = [&](const std::string& what) {
    return Status::Corrupt("append reply for frames " + std::to_string(first_frame) + "..: " + what);
  };
  if (body.value("first_frame", -1) != first_frame) return bad("first_frame is not " + std::to_string(first_frame));
  const auto frames = body.find("frames");
  if (frames == body.end() || !frames->is_array() || static_cast<int>(frames->size()) != count) {
    return bad("expected " + std::to_string(count) + " frames");
  }
  std::vector<AnsweredFrame> out(count);
  for (int i = 0; i < count; ++i) {
    const json& f = (*frames)[i];
    const std::string result = f.value("result", "");
    if (result == "no_person") {
      out[i].kind = RowKind::kNoPerson;
    } else if (result == "too_few_points") {
      out[i].kind = RowKind::kTooFewPoints;
    } else if (result == "ok" && f.contains("row") && f["row"].is_array() &&
               f["row"].size() == static_cast<size_t>(canonical::kChannelCount)) {
      for (int c = 0; c < canonical::kChannelCount; ++c) {
        if (!f["row"][c].is_number()) return bad("frame " + std::to_string(i) + " row holds a non-number");
        out[i].row[c] = f["row"][c].get<double>();
      }
    } else {
      return bad("frame " + std::to_string(i) + " has no result and row");
    }
  }
  return out;
}

Result<std::string> OpenSession(Connection& connection, const SessionSettings& settings) {
  Result<Reply> r = connection.CallOk(OpenSessionRequest(settings), "opening a session");
  if (!r.ok()) return r.status();
  if (!r->body.contains("session") || !r->body["session"].is_string()) {
    return Status::Corrupt("opening a session: the reply names no session");
  }
  return r->body["session"].get<std::string>();
}

Result<std::string> FetchSessionBvh(Connection& connection, const std::string& session) {
  Result<Reply> r = connection.CallOk(MakeRequest("session.bvh", json::object(), session), "fetching the BVH");
  if (!r.ok()) return r.status();
  if (!r->text.starts_with("HIERARCHY")) return Status::Corrupt("fetching the BVH: the reply is not a BVH file");
  return std::move(r->text);
}

Status CloseSession(Connection& connection, const std::string& session) {
  const Exchange e = connection.Call(MakeRequest("session.close", json::object(), session));
  // A retry of a close that was applied finds the session gone: closed.
  if (e.delivered() && e.attempts > 1 && e.reply.error_code() == "unknown_session") return Status::Ok();
  return e.ToStatus("closing the session");
}

Motion AssembleAnswered(std::span<const AnsweredFrame> frames, double fps) {
  MotionAssembler assembler(1.0 / fps);
  for (const AnsweredFrame& f : frames) {
    if (f.kind == RowKind::kEstimated) {
      PoseEstimate e;
      e.result = FrameResult::kOk;
      e.channels = f.row;
      assembler.AddEstimate(e);
    } else {
      assembler.AddMissing(f.kind == RowKind::kNoPerson);
    }
  }
  return assembler.Finish();
}

}  // namespace mocapnet::client
