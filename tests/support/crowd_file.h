// A crowd for the people limit's tests (kMaxPeoplePerFrame, mocapnet/
// tracking.h): one OpenPose BODY25 file of `people` people standing side by
// side in a 1920 x 1080 frame, every point visible.
#pragma once

#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace mocapnet::test_support {

// Writes the file (named as OpenPose names frame `frame`) into `dir`; returns its path.
inline std::string WriteCrowdFile(const std::string& dir, int people, int frame) {
  nlohmann::json doc = {{"version", 1.3}, {"people", nlohmann::json::array()}};
  for (int k = 0; k < people; ++k) {
    nlohmann::json body = nlohmann::json::array();
    for (int i = 0; i < 25; ++i) body.insert(body.end(), {60.0 + 100.0 * k + 2.0 * i, 300.0 + 20.0 * i, 0.9});
    doc["people"].push_back({{"person_id", {-1}}, {"pose_keypoints_2d", body}});
  }
  char name[64];
  std::snprintf(name, sizeof name, "/crowd_%012d_keypoints.json", frame);
  const std::string path = dir + name;
  std::ofstream(path) << doc.dump();
  return path;
}

}  // namespace mocapnet::test_support
