// The parts of the shared session store that need no Redis: its address
// and the stored form of a frame's input. (Against a real redis-server:
// tests/session_store_test.cpp.)
#include "redis_store.h"

#include <gtest/gtest.h>

namespace mocapnet::server {
namespace {

TEST(RedisUrl, ReadsHostPortAndDatabase) {
  Result<RedisAddress> a = ParseRedisUrl("redis://127.0.0.1:6380/3");
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a->host, "127.0.0.1");
  EXPECT_EQ(a->port, 6380);
  EXPECT_EQ(a->db, 3);
  EXPECT_EQ(ParseRedisUrl("redis://redis:6379")->db, 0);
}

TEST(RedisUrl, RefusesWhatIsNotHostPortNamingTheOption) {
  for (const char* bad : {"memroy", "redis://", "redis://host", "redis://host:0", "redis://host:70000",
                          "redis://host:6379/x", "redis://:6379", "http://host:6379"}) {
    const Status s = ParseRedisUrl(bad).status();
    EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << bad;
    EXPECT_NE(s.message().find("--session-store"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("redis://HOST:PORT[/DB]"), std::string::npos) << s.message();
  }
}

DetectionFrames TwoFrames() {
  DetectionFrames frames;
  Keypoints2D p;
  p.Set(0, 0.125f, -0.3f, 0.9f);
  p.Set(56, 1e-7f, 3.5f, 0.2f);
  Keypoints2D q = p;
  q.Set(3, -0.01f, 0.02f, 1.0f);
  frames.points = {{p, q}, {}};
  frames.detector_ids = {{4, -1}, {}};
  frames.selected = {0, -1};
  return frames;
}

TEST(FrameInput, RoundTripsBitForBitWithNoneOrSeveralPeople) {
  const DetectionFrames in = TwoFrames();
  DetectionFrames out;
  for (int f = 0; f < in.frames(); ++f) ASSERT_TRUE(DecodeFrameInput(EncodeFrameInput(in, f), "frame", &out).ok());
  ASSERT_EQ(out.frames(), 2);
  ASSERT_EQ(out.points[0].size(), 2u);
  EXPECT_TRUE(out.points[1].empty());
  EXPECT_EQ(out.detector_ids, in.detector_ids);
  for (size_t d = 0; d < 2; ++d) {
    EXPECT_EQ(out.points[0][d].xyv, in.points[0][d].xyv);
    EXPECT_EQ(out.points[0][d].confidences, in.points[0][d].confidences);
  }
}

TEST(FrameInput, ATruncatedRecordIsCorruptNamingWhere) {
  const std::string bytes = EncodeFrameInput(TwoFrames(), 0);
  DetectionFrames out;
  for (const std::string& bad : {bytes.substr(0, bytes.size() - 1), std::string("\xff\xff\xff\xff", 4), std::string()}) {
    const Status s = DecodeFrameInput(bad, "session s frame 7", &out);
    EXPECT_EQ(s.code(), Status::Code::kCorrupt);
    EXPECT_NE(s.message().find("session s frame 7"), std::string::npos) << s.message();
  }
  EXPECT_EQ(out.frames(), 0);  // nothing appended
}

}  // namespace
}  // namespace mocapnet::server
