#include "mocapnet/keypoints.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace mocapnet {
namespace {

using keypoints::kInputSize;
using keypoints::kLeftHandFirst;
using keypoints::kPointCount;
using keypoints::kRightHandFirst;

constexpr float kTolerance = 1e-6f;

// The 1920 x 1080 default camera: fx = fy = 1662.77, cx = 960, cy = 540.
const Camera kCamera = Camera::ForFrame(1920, 1080);

// Pixel position of normalized camera coordinates (u, v).
float PixelX(const Camera& c, double u) { return static_cast<float>(c.cx + c.fx * u); }
float PixelY(const Camera& c, double v) { return static_cast<float>(c.cy + c.fy * v); }

DetectedPerson EmptyPerson(KeypointFormat format) {
  DetectedPerson p;
  p.format = format;
  p.body.assign(3 * KeypointFormatPoints(format), 0.0f);
  return p;
}

void SetTriplet(std::vector<float>* values, int point, float x, float y, float c) {
  (*values)[3 * point] = x;
  (*values)[3 * point + 1] = y;
  (*values)[3 * point + 2] = c;
}

Keypoints2D MustMap(const DetectedPerson& person, const Camera& camera = kCamera,
                    float threshold = keypoints::kDefaultConfidenceThreshold) {
  Result<Keypoints2D> r = ToInternal(person, camera, threshold, "test");
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : Keypoints2D();
}

std::string MapError(const DetectedPerson& person, const std::string& where = "clip.json person 0") {
  Result<Keypoints2D> r = ToInternal(person, kCamera, keypoints::kDefaultConfidenceThreshold, where);
  EXPECT_FALSE(r.ok());
  if (r.ok()) return "";
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos) << "one line";
  return r.status().message();
}

TEST(KeypointsTest, PointNamesAreStableUniqueAndLowercase) {
  EXPECT_EQ(keypoints::PointName(0), "nose");
  EXPECT_EQ(keypoints::PointName(keypoints::kNeck), "neck");
  EXPECT_EQ(keypoints::PointName(keypoints::kLWrist), "lwrist");
  EXPECT_EQ(keypoints::PointName(keypoints::kMidHip), "midhip");
  EXPECT_EQ(keypoints::PointName(keypoints::kRHeel), "rheel");
  EXPECT_EQ(keypoints::PointName(kLeftHandFirst), "lhand.wrist");
  EXPECT_EQ(keypoints::PointName(kLeftHandFirst + 3), "lhand.thumb_end");
  EXPECT_EQ(keypoints::PointName(kLeftHandFirst + 4), "lhand.index1");
  EXPECT_EQ(keypoints::PointName(kLeftHandFirst + 15), "lhand.pinky_end");
  EXPECT_EQ(keypoints::PointName(kRightHandFirst), "rhand.wrist");
  EXPECT_EQ(keypoints::PointName(kRightHandFirst + 8), "rhand.mid2");
  EXPECT_EQ(keypoints::PointName(kPointCount - 1), "rhand.pinky_end");
  EXPECT_EQ(keypoints::PointName(-1), "invalid");
  EXPECT_EQ(keypoints::PointName(kPointCount), "invalid");

  std::set<std::string_view> names;
  for (int p = 0; p < kPointCount; ++p) {
    const std::string_view name = keypoints::PointName(p);
    names.insert(name);
    for (char c : name) EXPECT_FALSE(c >= 'A' && c <= 'Z') << name;
  }
  EXPECT_EQ(names.size(), static_cast<size_t>(kPointCount));
}

TEST(KeypointsTest, FormatNamesRoundTrip) {
  for (KeypointFormat f : {KeypointFormat::kBody25, KeypointFormat::kCoco18, KeypointFormat::kCoco17,
                           KeypointFormat::kInternal, KeypointFormat::kHalpe26, KeypointFormat::kCocoWholeBody,
                           KeypointFormat::kMediaPipe33}) {
    KeypointFormat parsed = KeypointFormat::kBody25;
    ASSERT_TRUE(ParseKeypointFormat(KeypointFormatName(f), &parsed));
    EXPECT_EQ(parsed, f);
    ASSERT_TRUE(KeypointFormatForPoints(KeypointFormatPoints(f), &parsed)) << "point counts tell formats apart";
    EXPECT_EQ(parsed, f);
  }
  EXPECT_EQ(KeypointFormatNames(),
            "\"body25\", \"coco18\", \"coco17\", \"internal\", \"halpe26\", \"coco-wholebody\", \"mediapipe33\"");
  EXPECT_EQ(KeypointFormatSizes(1), "25 (body25), 18 (coco18), 17 (coco17), 57 (internal), 26 (halpe26), "
                                    "133 (coco-wholebody) or 33 (mediapipe33)");
  KeypointFormat unchanged = KeypointFormat::kCoco17;
  EXPECT_FALSE(ParseKeypointFormat("BODY25 ", &unchanged));
  EXPECT_EQ(unchanged, KeypointFormat::kCoco17);
  EXPECT_EQ(KeypointFormatPoints(KeypointFormat::kBody25), 25);
  EXPECT_EQ(KeypointFormatPoints(KeypointFormat::kCoco18), 18);
  EXPECT_EQ(KeypointFormatPoints(KeypointFormat::kCoco17), 17);
  EXPECT_EQ(KeypointFormatPoints(KeypointFormat::kInternal), 57);
}

TEST(KeypointsTest, Body25NormalizesByTheCamera) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  // Hand-computed: fx = fy = 1920 / (2 tan 30 deg) = 1662.768775.
  SetTriplet(&p.body, keypoints::kNose, 960.0f + 1662.768775f * 0.1f, 540.0f, 0.9f);
  SetTriplet(&p.body, keypoints::kLWrist, 960.0f, 540.0f - 1662.768775f * 0.25f, 1.0f);
  SetTriplet(&p.body, keypoints::kRHeel, 0.0f, 1080.0f, 0.5f);  // bottom-left corner
  const Keypoints2D k = MustMap(p);
  EXPECT_NEAR(k.u(keypoints::kNose), 0.1f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kNose), 0.0f, kTolerance);
  EXPECT_TRUE(k.visible(keypoints::kNose));
  EXPECT_NEAR(k.u(keypoints::kLWrist), 0.0f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kLWrist), -0.25f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kRHeel), -960.0 / 1662.768775, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kRHeel), 540.0 / 1662.768775, kTolerance);
  EXPECT_EQ(k.xyv[3 * keypoints::kRHeel + 2], 1.0f) << "visibility is 0/1 (the networks' input), not the confidence";
  EXPECT_EQ(k.confidence(keypoints::kRHeel), 0.5f) << "the confidence travels beside it, for the refinement";
  EXPECT_EQ(k.confidence(keypoints::kNose), 0.9f);
  EXPECT_EQ(k.confidence(keypoints::kNeck), 0.0f) << "not visible";
  EXPECT_EQ(k.VisibleCount(), 3);
  // Everything else, hands included, is (0, 0, 0).
  for (int pt = 0; pt < kPointCount; ++pt) {
    if (pt == keypoints::kNose || pt == keypoints::kLWrist || pt == keypoints::kRHeel) continue;
    EXPECT_EQ(k.u(pt), 0.0f);
    EXPECT_EQ(k.v(pt), 0.0f);
    EXPECT_FALSE(k.visible(pt)) << keypoints::PointName(pt);
  }
}

TEST(KeypointsTest, ConfidenceThreshold) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  SetTriplet(&p.body, 0, 100, 100, 0.0999f);  // just below the default 0.1
  SetTriplet(&p.body, 1, 200, 200, 0.1f);     // at the threshold: visible
  SetTriplet(&p.body, 2, 300, 300, 0.5f);
  Keypoints2D k = MustMap(p);
  EXPECT_FALSE(k.visible(0));
  EXPECT_EQ(k.u(0), 0.0f);
  EXPECT_EQ(k.v(0), 0.0f);
  EXPECT_TRUE(k.visible(1));
  EXPECT_TRUE(k.visible(2));

  k = MustMap(p, kCamera, 0.6f);
  EXPECT_EQ(k.VisibleCount(), 0);
  k = MustMap(p, kCamera, 0.05f);
  EXPECT_EQ(k.VisibleCount(), 3);

  // A zero threshold would make every (0, 0, 0) "not found" point visible.
  for (float bad : {0.0f, -0.1f, 1.5f, std::numeric_limits<float>::quiet_NaN()}) {
    Result<Keypoints2D> r = ToInternal(p, kCamera, bad, "clip.json person 0");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("clip.json person 0: confidence threshold"), std::string::npos)
        << r.status().message();
  }
}

TEST(KeypointsTest, ADerivedPointTakesTheLowerConfidenceOfItsSourcesAndBody25WritesItBack) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kCoco17);
  SetTriplet(&p.body, 5, 900, 400, 0.8f);   // COCO-17 left shoulder
  SetTriplet(&p.body, 6, 1000, 400, 0.3f);  // right shoulder
  const Keypoints2D k = MustMap(p);
  ASSERT_TRUE(k.visible(keypoints::kNeck));
  EXPECT_EQ(k.confidence(keypoints::kNeck), 0.3f);
  EXPECT_EQ(k.confidence(keypoints::kLShoulder), 0.8f);
  const DetectedPerson back = ToBody25(k, kCamera);
  EXPECT_EQ(back.body[3 * keypoints::kNeck + 2], 0.3f);
  EXPECT_EQ(back.body[3 * keypoints::kRShoulder + 2], 0.3f);
  EXPECT_EQ(back.body[3 * keypoints::kNose + 2], 0.0f);
}

TEST(KeypointsTest, PortraitFrameIsIsotropic) {
  const Camera portrait = Camera::ForFrame(608, 1080);
  ASSERT_NEAR(portrait.fx, 1080 / (2 * std::tan(M_PI / 6)), 1e-9);
  ASSERT_EQ(portrait.cx, 304);
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  SetTriplet(&p.body, keypoints::kNeck, PixelX(portrait, 0.2), PixelY(portrait, -0.3), 1.0f);
  // 100 pixels right of and below the centre: the same u and v, since fx = fy.
  SetTriplet(&p.body, keypoints::kMidHip, 404.0f, 640.0f, 1.0f);
  const Keypoints2D k = MustMap(p, portrait);
  EXPECT_NEAR(k.u(keypoints::kNeck), 0.2f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kNeck), -0.3f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kMidHip), 100 / portrait.fx, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kMidHip), 100 / portrait.fx, kTolerance);
}

TEST(KeypointsTest, HandsMapOpenPoseJointsAndDropTheTips) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  p.left_hand.assign(63, 0.0f);
  p.right_hand.assign(63, 0.0f);
  // OpenPose hand point i sits at u = 0.01 i (left) / -0.01 i (right), v = 0.5.
  for (int i = 0; i < 21; ++i) {
    SetTriplet(&p.left_hand, i, PixelX(kCamera, 0.01 * i), PixelY(kCamera, 0.5), 1.0f);
    SetTriplet(&p.right_hand, i, PixelX(kCamera, -0.01 * i), PixelY(kCamera, 0.5), 1.0f);
  }
  const Keypoints2D k = MustMap(p);
  // Internal hand order <- OpenPose index, written out by hand.
  const int expected_source[16] = {0, 1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15, 17, 18, 19};
  for (int h = 0; h < 16; ++h) {
    EXPECT_NEAR(k.u(kLeftHandFirst + h), 0.01f * expected_source[h], kTolerance) << h;
    EXPECT_NEAR(k.v(kLeftHandFirst + h), 0.5f, kTolerance) << h;
    EXPECT_TRUE(k.visible(kLeftHandFirst + h));
    EXPECT_NEAR(k.u(kRightHandFirst + h), -0.01f * expected_source[h], kTolerance) << h;
  }
  EXPECT_NEAR(k.u(kLeftHandFirst + 4), 0.05f, kTolerance) << "index1 <- index MCP (5)";
  EXPECT_NEAR(k.u(kLeftHandFirst + 6), 0.07f, kTolerance) << "index end <- index DIP (7)";
  EXPECT_NEAR(k.u(kLeftHandFirst + 15), 0.19f, kTolerance) << "pinky end <- little DIP (19)";
  EXPECT_EQ(k.VisibleCount(), 32);
}

TEST(KeypointsTest, HandPointsFollowTheThreshold) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  p.left_hand.assign(63, 0.0f);
  SetTriplet(&p.left_hand, 0, 1000, 500, 0.05f);  // wrist below the threshold
  SetTriplet(&p.left_hand, 9, 1000, 500, 0.8f);   // middle MCP -> mid1
  const Keypoints2D k = MustMap(p);
  EXPECT_FALSE(k.visible(kLeftHandFirst));
  EXPECT_TRUE(k.visible(kLeftHandFirst + 7));
  EXPECT_EQ(k.VisibleCount(), 1);
}

TEST(KeypointsTest, Coco18MapsAndDerivesMidHip) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kCoco18);
  for (int i = 0; i < 18; ++i) SetTriplet(&p.body, i, PixelX(kCamera, 0.01 * (i + 1)), PixelY(kCamera, 0.1), 1.0f);
  Keypoints2D k = MustMap(p);
  // COCO-18 index -> BODY25 index, by hand.
  const int target[18] = {0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
  for (int i = 0; i < 18; ++i) EXPECT_NEAR(k.u(target[i]), 0.01f * (i + 1), kTolerance) << i;
  // rhip is COCO-18 point 8 (u 0.09), lhip point 11 (u 0.12).
  EXPECT_TRUE(k.visible(keypoints::kMidHip));
  EXPECT_NEAR(k.u(keypoints::kMidHip), 0.105f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kMidHip), 0.1f, kTolerance);
  for (int toe = keypoints::kLBigToe; toe <= keypoints::kRHeel; ++toe) EXPECT_FALSE(k.visible(toe));
  EXPECT_EQ(k.VisibleCount(), 19);

  SetTriplet(&p.body, 11, 0, 0, 0);  // no lhip: no midhip
  k = MustMap(p);
  EXPECT_FALSE(k.visible(keypoints::kLHip));
  EXPECT_FALSE(k.visible(keypoints::kMidHip));
  EXPECT_EQ(k.u(keypoints::kMidHip), 0.0f);
}

TEST(KeypointsTest, Coco17MapsLeftFirstAndDerivesNeckAndMidHip) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kCoco17);
  SetTriplet(&p.body, 1, PixelX(kCamera, 0.02), PixelY(kCamera, -0.4), 1.0f);   // left_eye
  SetTriplet(&p.body, 2, PixelX(kCamera, -0.02), PixelY(kCamera, -0.4), 1.0f);  // right_eye
  SetTriplet(&p.body, 5, PixelX(kCamera, 0.1), PixelY(kCamera, -0.3), 1.0f);    // left_shoulder
  SetTriplet(&p.body, 6, PixelX(kCamera, -0.1), PixelY(kCamera, -0.2), 1.0f);   // right_shoulder
  SetTriplet(&p.body, 9, PixelX(kCamera, 0.3), PixelY(kCamera, 0.0), 1.0f);     // left_wrist
  SetTriplet(&p.body, 11, PixelX(kCamera, 0.06), PixelY(kCamera, 0.1), 1.0f);   // left_hip
  SetTriplet(&p.body, 12, PixelX(kCamera, -0.04), PixelY(kCamera, 0.1), 1.0f);  // right_hip
  SetTriplet(&p.body, 16, PixelX(kCamera, -0.05), PixelY(kCamera, 0.5), 1.0f);  // right_ankle
  Keypoints2D k = MustMap(p);
  EXPECT_NEAR(k.u(keypoints::kLEye), 0.02f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kREye), -0.02f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kLShoulder), 0.1f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kRShoulder), -0.1f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kLWrist), 0.3f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kRAnkle), 0.5f, kTolerance);
  EXPECT_TRUE(k.visible(keypoints::kNeck));
  EXPECT_NEAR(k.u(keypoints::kNeck), 0.0f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kNeck), -0.25f, kTolerance);
  EXPECT_TRUE(k.visible(keypoints::kMidHip));
  EXPECT_NEAR(k.u(keypoints::kMidHip), 0.01f, kTolerance);
  EXPECT_NEAR(k.v(keypoints::kMidHip), 0.1f, kTolerance);
  EXPECT_FALSE(k.visible(keypoints::kNose));
  EXPECT_EQ(k.VisibleCount(), 10);

  // A shoulder below the threshold hides the neck; the other shoulder stays.
  SetTriplet(&p.body, 6, PixelX(kCamera, -0.1), PixelY(kCamera, -0.2), 0.05f);
  k = MustMap(p);
  EXPECT_FALSE(k.visible(keypoints::kRShoulder));
  EXPECT_TRUE(k.visible(keypoints::kLShoulder));
  EXPECT_FALSE(k.visible(keypoints::kNeck));
  EXPECT_EQ(k.u(keypoints::kNeck), 0.0f);
  EXPECT_TRUE(k.visible(keypoints::kMidHip));
}

TEST(KeypointsTest, InternalFormatMapsAll57Points) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kInternal);
  for (int i = 0; i < kPointCount; ++i) {
    if (i % 5 == 0) continue;  // some invisible
    SetTriplet(&p.body, i, PixelX(kCamera, 0.001 * i), PixelY(kCamera, -0.002 * i), 0.7f);
  }
  const Keypoints2D k = MustMap(p);
  for (int i = 0; i < kPointCount; ++i) {
    EXPECT_EQ(k.visible(i), i % 5 != 0) << i;
    if (i % 5 == 0) continue;
    EXPECT_NEAR(k.u(i), 0.001f * i, kTolerance);
    EXPECT_NEAR(k.v(i), -0.002f * i, kTolerance);
  }
}

TEST(KeypointsTest, RejectsWrongCounts) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  p.body.pop_back();
  std::string m = MapError(p);
  EXPECT_NE(m.find("clip.json person 0: body has 74 values, expected 75"), std::string::npos) << m;

  p = EmptyPerson(KeypointFormat::kCoco17);
  p.body.resize(54);
  m = MapError(p);
  EXPECT_NE(m.find("body has 54 values, expected 51 (17 coco17 points"), std::string::npos) << m;

  p = EmptyPerson(KeypointFormat::kBody25);
  p.left_hand.assign(60, 0.0f);
  m = MapError(p);
  EXPECT_NE(m.find("left hand has 60 values, expected 0 or 63"), std::string::npos) << m;

  p = EmptyPerson(KeypointFormat::kBody25);
  p.right_hand.assign(64, 0.0f);
  m = MapError(p);
  EXPECT_NE(m.find("right hand has 64 values"), std::string::npos) << m;

  p = EmptyPerson(KeypointFormat::kInternal);
  p.left_hand.assign(63, 0.0f);
  m = MapError(p);
  EXPECT_NE(m.find("left hand must be empty for the internal format"), std::string::npos) << m;
}

TEST(KeypointsTest, RejectsNonFiniteValuesNamingTheField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();

  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  p.body[3 * 7] = nan;
  EXPECT_EQ(MapError(p), "clip.json person 0: body point 7 (lwrist) x is NaN, expected a finite number");

  p = EmptyPerson(KeypointFormat::kBody25);
  p.body[3 * 2 + 1] = -inf;
  EXPECT_NE(MapError(p).find("body point 2 (rshoulder) y is -inf"), std::string::npos);

  // Even below the threshold a NaN is an error: it means a broken detector.
  p = EmptyPerson(KeypointFormat::kBody25);
  p.body[3 * 24 + 2] = nan;
  EXPECT_NE(MapError(p).find("body point 24 (rheel) confidence is NaN"), std::string::npos);

  // COCO-17 point 7 is the left elbow: the name follows the format.
  p = EmptyPerson(KeypointFormat::kCoco17);
  p.body[3 * 7] = inf;
  EXPECT_NE(MapError(p).find("body point 7 (lelbow) x is inf"), std::string::npos);

  p = EmptyPerson(KeypointFormat::kBody25);
  p.left_hand.assign(63, 0.0f);
  p.left_hand[3 * 4 + 1] = nan;  // a tip: unused, still checked
  EXPECT_NE(MapError(p).find("left hand point 4 (thumb_tip) y is NaN"), std::string::npos);
}

TEST(KeypointsTest, RejectsConfidenceOutsideZeroOne) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  p.body[3 * 3 + 2] = 1.5f;
  std::string m = MapError(p);
  EXPECT_NE(m.find("body point 3 (relbow) confidence 1.5 is outside [0, 1]"), std::string::npos) << m;

  p = EmptyPerson(KeypointFormat::kBody25);
  p.right_hand.assign(63, 0.0f);
  p.right_hand[3 * 20 + 2] = -0.25f;
  m = MapError(p);
  EXPECT_NE(m.find("right hand point 20 (pinky_tip) confidence -0.25"), std::string::npos) << m;
}

TEST(KeypointsTest, RejectsAnInvalidCamera) {
  Camera bad = kCamera;
  bad.width = -5;
  DetectedPerson p = EmptyPerson(KeypointFormat::kBody25);
  Result<Keypoints2D> r = ToInternal(p, bad, keypoints::kDefaultConfidenceThreshold, "clip.json person 0");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("clip.json person 0: camera: frame size"), std::string::npos)
      << r.status().message();
  bad = kCamera;
  bad.fx = 0;
  EXPECT_FALSE(ToInternal(p, bad).ok());
}

TEST(KeypointsTest, ToBody25WritesPixels) {
  Keypoints2D k;
  k.Set(keypoints::kNose, 0.1f, 0.0f);
  k.Set(kLeftHandFirst + 4, -0.2f, 0.3f);   // lhand.index1 -> OpenPose 5
  k.Set(kRightHandFirst + 15, 0.0f, 0.0f);  // rhand.pinky_end -> OpenPose 19
  const DetectedPerson p = ToBody25(k, kCamera);
  EXPECT_EQ(p.format, KeypointFormat::kBody25);
  ASSERT_EQ(p.body.size(), 75u);
  ASSERT_EQ(p.left_hand.size(), 63u);
  ASSERT_EQ(p.right_hand.size(), 63u);
  EXPECT_NEAR(p.body[0], 960 + 0.1 * kCamera.fx, 1e-3);
  EXPECT_NEAR(p.body[1], 540, 1e-3);
  EXPECT_EQ(p.body[2], 1.0f);
  for (size_t i = 3; i < p.body.size(); ++i) EXPECT_EQ(p.body[i], 0.0f) << i;
  EXPECT_NEAR(p.left_hand[3 * 5], 960 - 0.2 * kCamera.fx, 1e-3);
  EXPECT_NEAR(p.left_hand[3 * 5 + 1], 540 + 0.3 * kCamera.fy, 1e-3);
  EXPECT_EQ(p.left_hand[3 * 5 + 2], 1.0f);
  EXPECT_NEAR(p.right_hand[3 * 19], 960, 1e-3);
  EXPECT_EQ(p.right_hand[3 * 19 + 2], 1.0f);
}

// A deterministic mix of visible and invisible points everywhere.
Keypoints2D SamplePoints() {
  Keypoints2D k;
  for (int p = 0; p < kPointCount; ++p) {
    if (p % 7 == 3) continue;
    k.Set(p, static_cast<float>(std::sin(p * 1.3) * 0.4), static_cast<float>(std::cos(p * 0.7) * 0.5));
  }
  return k;
}

TEST(KeypointsTest, ToBody25RoundTripsThroughToInternal) {
  for (const Camera& camera : {kCamera, Camera::ForFrame(608, 1080), Camera::ForFrame(640, 480)}) {
    const Keypoints2D k = SamplePoints();
    const DetectedPerson p = ToBody25(k, camera);
    // The finger tips the internal format drops are written invisible.
    for (int tip : {4, 8, 12, 16, 20}) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(p.left_hand[3 * tip + c], 0.0f);
        EXPECT_EQ(p.right_hand[3 * tip + c], 0.0f);
      }
    }
    const Keypoints2D back = MustMap(p, camera);
    for (int i = 0; i < kInputSize; ++i) EXPECT_NEAR(back.xyv[i], k.xyv[i], kTolerance) << i;
    EXPECT_EQ(back.VisibleCount(), k.VisibleCount());
  }
}

TEST(KeypointsTest, VisibleCount) {
  Keypoints2D k;
  EXPECT_EQ(k.VisibleCount(), 0);
  k.Set(0, 0, 0);
  k.Set(56, 1, 1);
  EXPECT_EQ(k.VisibleCount(), 2);
  k.Hide(0);
  EXPECT_EQ(k.VisibleCount(), 1);
}


TEST(KeypointsTest, Halpe26MapsNeckHipAndFeet) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kHalpe26);
  const struct {
    int source, target;
  } points[] = {{0, keypoints::kNose},       {5, keypoints::kLShoulder}, {6, keypoints::kRShoulder},
                {18, keypoints::kNeck},      {19, keypoints::kMidHip},   {20, keypoints::kLBigToe},
                {21, keypoints::kRBigToe},   {22, keypoints::kLSmallToe}, {23, keypoints::kRSmallToe},
                {24, keypoints::kLHeel},     {25, keypoints::kRHeel}};
  for (const auto& m : points) SetTriplet(&p.body, m.source, PixelX(kCamera, 0.01 * m.source), PixelY(kCamera, 0.1), 1.0f);
  SetTriplet(&p.body, 17, PixelX(kCamera, 0.5), PixelY(kCamera, 0.5), 1.0f);  // head top: no internal point
  const Keypoints2D k = MustMap(p);
  for (const auto& m : points) {
    EXPECT_TRUE(k.visible(m.target)) << m.source;
    EXPECT_NEAR(k.u(m.target), 0.01f * m.source, kTolerance) << m.source << " -> " << keypoints::PointName(m.target);
  }
  EXPECT_NEAR(k.u(keypoints::kNeck), 0.18f, kTolerance) << "the detector's own neck, not the shoulders' midpoint";
  EXPECT_EQ(k.VisibleCount(), 11) << "the head top is dropped";
}

TEST(KeypointsTest, CocoWholeBodyMapsFeetAndHands) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kCocoWholeBody);
  for (int i = 0; i < 133; ++i) SetTriplet(&p.body, i, PixelX(kCamera, 0.001 * i), PixelY(kCamera, -0.001 * i), 1.0f);
  const Keypoints2D k = MustMap(p);
  EXPECT_NEAR(k.u(keypoints::kLEye), 0.001f, kTolerance) << "COCO-17 first";
  EXPECT_NEAR(k.u(keypoints::kLBigToe), 0.017f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kLSmallToe), 0.018f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kLHeel), 0.019f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kRBigToe), 0.020f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kRHeel), 0.022f, kTolerance);
  EXPECT_NEAR(k.u(kLeftHandFirst), 0.091f, kTolerance) << "left hand wrist <- 91";
  EXPECT_NEAR(k.u(kLeftHandFirst + 4), 0.096f, kTolerance) << "index1 <- 91 + 5 (MCP)";
  EXPECT_NEAR(k.u(kRightHandFirst + 15), 0.112f + 0.019f, kTolerance) << "pinky end <- 112 + 19 (DIP)";
  EXPECT_NEAR(k.u(keypoints::kNeck), 0.0055f, kTolerance) << "neck derived from the shoulders 5 and 6";
  EXPECT_NEAR(k.u(keypoints::kMidHip), 0.0115f, kTolerance);
  EXPECT_EQ(k.VisibleCount(), kPointCount) << "every internal point";

  p.left_hand.assign(63, 0.0f);
  EXPECT_NE(MapError(p).find("left hand must be empty for the coco-wholebody format"), std::string::npos);
}

TEST(KeypointsTest, MediaPipe33MapsHeelsAndFootIndexAndDerivesTheTorso) {
  DetectedPerson p = EmptyPerson(KeypointFormat::kMediaPipe33);
  for (int i = 0; i < 33; ++i) SetTriplet(&p.body, i, PixelX(kCamera, 0.01 * i), PixelY(kCamera, 0.0), 0.8f);
  const Keypoints2D k = MustMap(p);
  const struct {
    int source, target;
  } points[] = {{0, keypoints::kNose},    {2, keypoints::kLEye},      {5, keypoints::kREye},
                {7, keypoints::kLEar},    {8, keypoints::kREar},      {11, keypoints::kLShoulder},
                {16, keypoints::kRWrist}, {23, keypoints::kLHip},     {28, keypoints::kRAnkle},
                {29, keypoints::kLHeel},  {30, keypoints::kRHeel},    {31, keypoints::kLBigToe},
                {32, keypoints::kRBigToe}};
  for (const auto& m : points) EXPECT_NEAR(k.u(m.target), 0.01f * m.source, kTolerance) << m.source;
  EXPECT_NEAR(k.u(keypoints::kNeck), 0.115f, kTolerance);
  EXPECT_NEAR(k.u(keypoints::kMidHip), 0.235f, kTolerance);
  EXPECT_FALSE(k.visible(keypoints::kLSmallToe));
  EXPECT_FALSE(k.visible(kLeftHandFirst)) << "the pose model's knuckles are not hand points";
  EXPECT_EQ(k.VisibleCount(), 23);
}

TEST(KeypointsTest, LayoutPointsSayWhatEachLayoutGives) {
  auto count = [](const PointMask& m) { return static_cast<int>(std::count(m.begin(), m.end(), true)); };
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kInternal, false)), 57);
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kBody25, true)), 57);
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kBody25, false)), 25);
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kCoco18, false)), 19) << "18 + midhip";
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kCoco17, false)), 19) << "17 + neck + midhip";
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kHalpe26, false)), 25) << "all of BODY25's body";
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kCocoWholeBody, false)), 57);
  EXPECT_EQ(count(LayoutPoints(KeypointFormat::kMediaPipe33, false)), 23) << "no small toes";
  const PointMask coco = LayoutPoints(KeypointFormat::kCoco17, false);
  EXPECT_TRUE(coco[keypoints::kNeck]);
  EXPECT_FALSE(coco[keypoints::kLHeel]);

  // The mask agrees with the mapping: a fully visible detection shows exactly its points.
  for (KeypointFormat f : {KeypointFormat::kCoco17, KeypointFormat::kHalpe26, KeypointFormat::kMediaPipe33}) {
    DetectedPerson p = EmptyPerson(f);
    for (int i = 0; i < KeypointFormatPoints(f); ++i) SetTriplet(&p.body, i, 900.0f + i, 500.0f, 1.0f);
    const Keypoints2D k = MustMap(p);
    const PointMask mask = LayoutPoints(f, false);
    for (int i = 0; i < kPointCount; ++i) EXPECT_EQ(k.visible(i), mask[i]) << KeypointFormatName(f) << " " << i;
  }

  KeypointFormat format;
  bool hands = false;
  ASSERT_TRUE(ParseLayout("body25-hands", &format, &hands));
  EXPECT_EQ(format, KeypointFormat::kBody25);
  EXPECT_TRUE(hands);
  ASSERT_TRUE(ParseLayout("mediapipe33", &format, &hands));
  EXPECT_EQ(format, KeypointFormat::kMediaPipe33);
  EXPECT_FALSE(hands);
  EXPECT_FALSE(ParseLayout("body25+hands", &format, &hands));

  Keypoints2D all;
  for (int i = 0; i < kPointCount; ++i) all.Set(i, 0.1f, 0.2f);
  ApplyPointMask(coco, &all);
  EXPECT_EQ(all.VisibleCount(), 19);
  EXPECT_EQ(all.u(keypoints::kLHeel), 0.0f);
}

TEST(KeypointsTest, CoordinateRuleLooksAtTheWholeInput) {
  DetectedPerson a = EmptyPerson(KeypointFormat::kBody25), b = EmptyPerson(KeypointFormat::kBody25);
  SetTriplet(&a.body, 0, -0.07f, 1.03f, 1.0f);
  SetTriplet(&b.body, 0, 0.5f, 0.5f, 1.0f);
  EXPECT_EQ(ResolveCoordinates(Coordinates::kAuto, {&a, &b}), Coordinates::kNormalized);
  SetTriplet(&b.body, 3, 640.0f, 360.0f, 0.0f);  // an invisible point in pixels still says pixels
  EXPECT_EQ(ResolveCoordinates(Coordinates::kAuto, {&a, &b}), Coordinates::kPixels);
  EXPECT_EQ(ResolveCoordinates(Coordinates::kNormalized, {&a, &b}), Coordinates::kNormalized);
  EXPECT_EQ(ResolveCoordinates(Coordinates::kPixels, {&a}), Coordinates::kPixels);
  b.body[0] = std::numeric_limits<float>::quiet_NaN();
  SetTriplet(&b.body, 3, 0.0f, 0.0f, 0.0f);
  EXPECT_EQ(ResolveCoordinates(Coordinates::kAuto, {&b}), Coordinates::kNormalized) << "NaN is ToInternal's to refuse";

  NormalizedToPixels(1000, 500, &a);
  EXPECT_FLOAT_EQ(a.body[0], -70.0f);
  EXPECT_FLOAT_EQ(a.body[1], 515.0f);
  EXPECT_FLOAT_EQ(a.body[2], 1.0f) << "confidence untouched";

  Coordinates c = Coordinates::kAuto;
  ASSERT_TRUE(ParseCoordinates("pixels", &c));
  EXPECT_EQ(c, Coordinates::kPixels);
  EXPECT_FALSE(ParseCoordinates("Pixels", &c));
  EXPECT_EQ(CoordinatesName(Coordinates::kNormalized), "normalized");
}

TEST(CameraTest, FovSetsTheFocalLengthAcrossTheLongerSide) {
  const Camera wide = Camera::ForFrame(1920, 1080, 80.0);
  EXPECT_NEAR(wide.fx, 960.0 / std::tan(40.0 * M_PI / 180.0), 1e-9);
  EXPECT_NEAR(wide.FovDegrees(), 80.0, 1e-9);
  EXPECT_NEAR(Camera::ForFrame(608, 1080, 70.0).FovDegrees(), 70.0, 1e-9) << "portrait: across the height";
  EXPECT_NEAR(Camera::ForFrame(1920, 1080).fx, 1662.77, 0.01);

  Result<Camera> ok = Camera::WithFov(1920, 1080, 65.0);
  ASSERT_TRUE(ok.ok());
  EXPECT_NEAR(ok->FovDegrees(), 65.0, 1e-9);
  for (double bad : {0.0, 0.5, 179.5, 180.0, -60.0, std::numeric_limits<double>::quiet_NaN()}) {
    Result<Camera> r = Camera::WithFov(1920, 1080, bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("is outside [1, 179] degrees"), std::string::npos) << r.status().message();
  }
  Result<Camera> focal = Camera::WithFocal(1920, 1080, 1000.0);
  ASSERT_TRUE(focal.ok());
  EXPECT_EQ(focal->fx, 1000.0);
  EXPECT_EQ(focal->cx, 960.0);
  EXPECT_EQ(Camera::WithFocal(1920, 1080, 0.0).status().message(), "fx 0 is outside [1, 1e+06] pixels");
  EXPECT_EQ(Camera::WithIntrinsics(1920, 1080, 1000, -5, 960, 540).status().message(),
            "fy -5 is outside [1, 1e+06] pixels");
  EXPECT_EQ(Camera::WithIntrinsics(1920, 1080, 1000, 1000, 2000, 540).status().message(),
            "cx 2000 is outside the frame [0, 1920]");
  EXPECT_EQ(Camera::WithIntrinsics(1920, 1080, 1000, 1000, 960, -1).status().message(),
            "cy -1 is outside the frame [0, 1080]");
}

}  // namespace
}  // namespace mocapnet
