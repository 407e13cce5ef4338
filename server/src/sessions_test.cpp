#include "sessions.h"

#include <gtest/gtest.h>

#include <thread>

#include "mocapnet/pose_model.h"

namespace mocapnet::server {
namespace {

std::shared_ptr<const PoseModel> SharedModel() {
  static std::shared_ptr<const PoseModel> model = *PoseModel::Load(MOCAPNET_SOURCE_DIR "/models/lambda-2.0");
  return model;
}
const PoseModel& Model() { return *SharedModel(); }

TrackedMotion Motion() {
  Result<TrackedMotion> motion =
      TrackedMotion::Create(PeopleMode::kMain, TemporalOptions{}, 30, Model(), nullptr, Camera::ForFrame(640, 480));
  return std::move(*motion);
}

SessionSettings Settings() {
  SessionSettings s;
  s.width = 640;
  s.height = 480;
  return s;
}

TEST(SessionStore, OpensUpToTheLimitWithDistinctIds) {
  SessionStore store(SessionLimits{3, 3, 100, std::chrono::seconds(60)});
  std::set<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    Result<std::shared_ptr<Session>> s = store.Open(Settings(), Motion());
    ASSERT_TRUE(s.ok());
    EXPECT_EQ((*s)->id.size(), 32u);
    ids.insert((*s)->id);
  }
  EXPECT_EQ(ids.size(), 3u);
  Result<std::shared_ptr<Session>> full = store.Open(Settings(), Motion());
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(full.status().code(), Status::Code::kUnavailable);
  EXPECT_NE(full.status().message().find("limit is 3"), std::string::npos);
  EXPECT_TRUE(store.Close(*ids.begin()));
  EXPECT_FALSE(store.Close(*ids.begin()));
  EXPECT_TRUE(store.Open(Settings(), Motion()).ok());
}

TEST(SessionStore, ExpiresIdleSessionsAndRemembersThem) {
  SessionStore store(SessionLimits{8, 8, 100, std::chrono::seconds(10)});
  const std::string idle = (*store.Open(Settings(), Motion()))->id;
  std::shared_ptr<Session> busy = *store.Open(Settings(), Motion());
  const Clock::time_point later = Clock::now() + std::chrono::seconds(11);
  {
    MutexLock lock(&busy->mutex);  // a request is working on it
    EXPECT_EQ(store.ExpireIdle(later), 1);
  }
  EXPECT_EQ(store.open(), 1);
  Result<std::shared_ptr<Session>> gone = store.Find(idle);
  ASSERT_FALSE(gone.ok());
  EXPECT_TRUE(store.Expired(idle));
  EXPECT_NE(gone.status().message().find("expired"), std::string::npos);
  EXPECT_FALSE(store.Expired("0123"));
  EXPECT_NE(store.Find("0123").status().message().find("no session 0123"), std::string::npos);
  EXPECT_TRUE(store.Find(busy->id).ok());
}

TEST(Session, AnAppendWaitsForItsTurnAndTimesOut) {
  Session session("s", Settings(), Motion());
  std::thread earlier([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    MutexLock lock(&session.mutex);
    BatchingEstimator batcher(SharedModel(), BatchingOptions{}, [](int) {});
    DetectionFrames no_person;  // one frame, nobody in it
    no_person.points.emplace_back();
    no_person.detector_ids.emplace_back();
    no_person.selected.push_back(-1);
    session.motion.Append(no_person, batcher);
    session.NotifyAppended();
  });
  {
    MutexLock lock(&session.mutex);
    EXPECT_TRUE(session.WaitForTurn(1, std::chrono::milliseconds(5000)));
    EXPECT_EQ(session.motion.frames(), 1);
    EXPECT_FALSE(session.WaitForTurn(5, std::chrono::milliseconds(20)));
  }
  earlier.join();
}

TEST(SessionStore, AsACacheEvictsTheLeastRecentlyUsedAndRemembersNoExpiry) {
  SessionStore cache(SessionLimits{2, 1, 100, std::chrono::seconds(60)}, SessionStore::Role::kCache);
  const std::string a(32, 'a'), b(32, 'b'), c(32, 'c');
  ASSERT_TRUE(cache.Open(Settings(), Motion(), a, "one").ok());
  ASSERT_TRUE(cache.Open(Settings(), Motion(), b, "one").ok());  // owners are the shared store's to count
  {
    std::shared_ptr<Session> recent = *cache.Find(b);
    MutexLock lock(&recent->mutex);
    recent->last_used = Clock::now() + std::chrono::seconds(1);
  }
  std::shared_ptr<Session> first = *cache.Find(a);
  ASSERT_TRUE(cache.Open(Settings(), Motion(), c, "one").ok());  // full: a, the least recent, makes room
  EXPECT_FALSE(cache.Find(a).ok());
  {
    MutexLock lock(&first->mutex);
    EXPECT_TRUE(first->closed);  // a request holding it looks the session up again
  }
  EXPECT_TRUE(cache.Find(b).ok() && cache.Find(c).ok());
  EXPECT_EQ(cache.ExpireIdle(Clock::now() + std::chrono::seconds(120)), 2);
  EXPECT_FALSE(cache.Expired(b));  // it lives on in the shared store
  EXPECT_EQ(cache.open(), 0);
}

TEST(SessionStore, AsACacheRefusesOnlyWhenEverySessionIsBusy) {
  SessionStore cache(SessionLimits{1, 1, 100, std::chrono::seconds(60)}, SessionStore::Role::kCache);
  std::shared_ptr<Session> busy = *cache.Open(Settings(), Motion(), std::string(32, 'a'));
  MutexLock lock(&busy->mutex);
  const Result<std::shared_ptr<Session>> refused = cache.Open(Settings(), Motion(), std::string(32, 'b'));
  EXPECT_EQ(refused.status().code(), Status::Code::kUnavailable);
}

TEST(SessionStore, DropRemovesOnlyTheSessionItIsGiven) {
  SessionStore cache(SessionLimits{2, 2, 100, std::chrono::seconds(60)}, SessionStore::Role::kCache);
  const std::string id(32, 'a');
  std::shared_ptr<Session> old = *cache.Open(Settings(), Motion(), id);
  cache.Drop(*old);
  std::shared_ptr<Session> reloaded = *cache.Open(Settings(), Motion(), id);
  cache.Drop(*old);  // a late drop of the old state leaves the reloaded one
  EXPECT_EQ(*cache.Find(id), reloaded);
}

}  // namespace
}  // namespace mocapnet::server
