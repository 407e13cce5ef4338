#include "mocapnet/offline/retarget.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "mocapnet/kinematics.h"
#include "mocapnet/offline/asf_amc.h"
#include "mocapnet/offline/evaluate.h"

namespace mocapnet {

namespace {

// Canonical bones: joint -> the joint (or end site) its bone points at.
constexpr std::pair<const char*, const char*> kCanonicalBones[] = {
    {"abdomen", "chest"},        {"chest", "neck"},           {"neck", "head"},
    {"rCollar", "rShldr"},       {"rShldr", "rForeArm"},      {"rForeArm", "rHand"},
    {"rHand", "rMid1"},          {"lCollar", "lShldr"},       {"lShldr", "lForeArm"},
    {"lForeArm", "lHand"},       {"lHand", "lMid1"},          {"rThigh", "rShin"},
    {"rShin", "rFoot"},          {"rFoot", "rFoot/End"},      {"lThigh", "lShin"},
    {"lShin", "lFoot"},          {"lFoot", "lFoot/End"},
};

// The tables below give each driven canonical joint its source joint, and an
// aim (the source joint's child) for the bones whose direction is matched:
// the lower spine (abdomen), upper arms, thighs, shins and feet. The chest,
// neck, head, forearms and hands keep the source's rotation relative to
// their parent: the daz rest pose bends them where the ASF's is straight
// (the forearm points 17 degrees forward of the upper arm), and the cgspeed
// daz-friendly files treat the two rest poses as corresponding; matching
// their directions instead puts the wrists 7 cm from the daz copies of the
// same trials, against 3-4 cm this way (retarget --compare, models/README.md).
// The collars are not driven: the daz files keep them at rest (their channels
// are zero in every frame), and so do the buttocks, eyes and fingers.

// cgspeed Motionbuilder-friendly: the ASF skeleton with the thorax and wrist
// bones shortened to zero: LowerBack (lowerback), Spine (upperback), Spine1
// (thorax), Neck (lowerneck), Neck1 (upperneck), Head; RightArm (humerus),
// RightForeArm (radius), RightHand (wrist), RightFingerBase (hand).
const std::vector<JointCorrespondence> kMotionBuilder = {
    {"hip", "Hips", ""},
    {"abdomen", "Spine", "Spine1"},
    {"chest", "Spine1", ""},
    {"neck", "Neck", ""},
    {"head", "Head", ""},
    {"rShldr", "RightArm", "RightForeArm"},
    {"rForeArm", "RightForeArm", ""},
    {"rHand", "RightHand", ""},
    {"lShldr", "LeftArm", "LeftForeArm"},
    {"lForeArm", "LeftForeArm", ""},
    {"lHand", "LeftHand", ""},
    {"rThigh", "RightUpLeg", "RightLeg"},
    {"rShin", "RightLeg", "RightFoot"},
    {"rFoot", "RightFoot", "RightToeBase"},
    {"lThigh", "LeftUpLeg", "LeftLeg"},
    {"lShin", "LeftLeg", "LeftFoot"},
    {"lFoot", "LeftFoot", "LeftToeBase"},
};

// cgspeed 3dsMax-friendly: the Motionbuilder skeleton under other names
// (lowerback, Chest, Chest2, lowerneck, Neck, Head; RightCollar,
// RightShoulder, RightElbow, RightWrist, rhand), with the arms hanging down
// at rest.
const std::vector<JointCorrespondence> k3dsMax = {
    {"hip", "Hips", ""},
    {"abdomen", "Chest", "Chest2"},
    {"chest", "Chest2", ""},
    {"neck", "lowerneck", ""},
    {"head", "Head", ""},
    {"rShldr", "RightShoulder", "RightElbow"},
    {"rForeArm", "RightElbow", ""},
    {"rHand", "RightWrist", ""},
    {"lShldr", "LeftShoulder", "LeftElbow"},
    {"lForeArm", "LeftElbow", ""},
    {"lHand", "LeftWrist", ""},
    {"rThigh", "RightHip", "RightKnee"},
    {"rShin", "RightKnee", "RightAnkle"},
    {"rFoot", "RightAnkle", "RightToe"},
    {"lThigh", "LeftHip", "LeftKnee"},
    {"lShin", "LeftKnee", "LeftAnkle"},
    {"lFoot", "LeftAnkle", "LeftToe"},
};

// CMU ASF/AMC (asf_amc.h names each joint after the bone starting there).
const std::vector<JointCorrespondence> kAsf = {
    {"hip", "root", ""},
    {"abdomen", "upperback", "thorax"},
    {"chest", "thorax", ""},
    {"neck", "lowerneck", ""},
    {"head", "head", ""},
    {"rShldr", "rhumerus", "rradius"},
    {"rForeArm", "rradius", ""},
    {"rHand", "rwrist", ""},
    {"lShldr", "lhumerus", "lradius"},
    {"lForeArm", "lradius", ""},
    {"lHand", "lwrist", ""},
    {"rThigh", "rfemur", "rtibia"},
    {"rShin", "rtibia", "rfoot"},
    {"rFoot", "rfoot", "rtoes"},
    {"lThigh", "lfemur", "ltibia"},
    {"lShin", "ltibia", "lfoot"},
    {"lFoot", "lfoot", "ltoes"},
};

// iClone / Character Creator (the IClone-CMU-Mocap conversions of the CMU
// trials): RL_BoneRoot (the ground, turned -90 degrees about X to make Y
// up; absent from most files) > CC_Base_Hip > Waist > Spine01 > Spine02 >
// NeckTwist01 > NeckTwist02 > Head, the clavicles on Spine02, the thighs on
// CC_Base_Pelvis (a fixed 11.77 degrees from the hip). Every file has the
// same rig (the same offsets). Its joint frames, read from the rest frame
// subject 7's files prepend (the same channels in every one of them) and
// checked by fitting one constant alignment per bone against the other
// conventions' copies of six trials (models/README.md):
// - CC_Base_Hip has the canonical axes (X left, Y up, Z forward): the hip
//   takes its rotation as it is, as the other conventions' hip does;
// - the spine (Spine01 for the abdomen, Spine02 for the chest) is not
//   aimed: it copies the source's rotation relative to the parent less the
//   rest frame's (JointCorrespondence::rest_x_degrees: Waist 16.24 and
//   Spine01 -21.25 degrees about X, so Spine01 is turned -5.01 from the hip;
//   Spine02 -5.31 from Spine01). Aimed along
//   the CC spine bones instead, the trunk came out 2-6 degrees pitched from
//   every reference and the joints 1-4.5 mm further; aiming the hip at the
//   waist (the first version) pitched the hip 12 degrees;
// - every other driven joint has its local Y along its bone and its local Z
//   forward in the canonical rest pose, the feet (whose bone points forward)
//   Z up: each is aimed, and the rotation about the bone is fixed by
//   matching the joint's local Z with the canonical Z (feet: Y). The
//   smallest rotation between the aims alone (the first version) turned the
//   thighs 140 degrees, the shins 90, the feet 150 about their bones. The
//   neck stays aimed: from the rest frame (21.56 degrees) it matches the
//   cgspeed and ASF/AMC copies to 0.5 degrees but the daz ones only to 16,
//   as those two conventions differ (aimed: 6-11 against both).
// The collars, buttocks, fingers and eyes are not driven, as in the other
// conventions. The forearms are aimed along their parent (JointCorrespondence::
// aim_along_parent): a straight CC arm gives the daz rest bend, as the other
// conventions' copied elbow rotations do; aimed at their own canonical bone
// they put the wrists 5-8 cm from the other conventions' copies of the same
// trials, against 0.3-3.7 cm this way. The head aims at the right eye (its
// line through CC_Base_FacialBone holds a constant rotation in every frame).
const std::vector<JointCorrespondence> kCharacterCreator = {
    {"hip", "CC_Base_Hip", ""},
    {"abdomen", "CC_Base_Spine01", "", nullptr, 0, 'Z', false, 16.24 - 21.25},
    {"chest", "CC_Base_Spine02", "", nullptr, 0, 'Z', false, -5.31},
    {"neck", "CC_Base_NeckTwist01", "CC_Base_NeckTwist02", nullptr, 'Z', 'Z'},
    {"head", "CC_Base_Head", "CC_Base_R_Eye", "rightEye", 'Z', 'Z'},
    {"rShldr", "CC_Base_R_Upperarm", "CC_Base_R_Forearm", nullptr, 'Z', 'Z'},
    {"rForeArm", "CC_Base_R_Forearm", "CC_Base_R_Hand", nullptr, 'Z', 'Z', true},
    {"rHand", "CC_Base_R_Hand", "CC_Base_R_Mid1", nullptr, 'Z', 'Z'},
    {"lShldr", "CC_Base_L_Upperarm", "CC_Base_L_Forearm", nullptr, 'Z', 'Z'},
    {"lForeArm", "CC_Base_L_Forearm", "CC_Base_L_Hand", nullptr, 'Z', 'Z', true},
    {"lHand", "CC_Base_L_Hand", "CC_Base_L_Mid1", nullptr, 'Z', 'Z'},
    {"rThigh", "CC_Base_R_Thigh", "CC_Base_R_Calf", nullptr, 'Z', 'Z'},
    {"rShin", "CC_Base_R_Calf", "CC_Base_R_Foot", nullptr, 'Z', 'Z'},
    {"rFoot", "CC_Base_R_Foot", "CC_Base_R_ToeBase", nullptr, 'Z', 'Y'},
    {"lThigh", "CC_Base_L_Thigh", "CC_Base_L_Calf", nullptr, 'Z', 'Z'},
    {"lShin", "CC_Base_L_Calf", "CC_Base_L_Foot", nullptr, 'Z', 'Z'},
    {"lFoot", "CC_Base_L_Foot", "CC_Base_L_ToeBase", nullptr, 'Z', 'Y'},
};

std::vector<JointCorrespondence> BuildIdentity() {
  const Armature& a = CanonicalArmature();
  std::vector<JointCorrespondence> out;
  for (int j = 0; j < a.joint_count(); ++j) {
    if (a.is_end_site[j]) continue;
    out.push_back({a.names[j].c_str(), a.names[j].c_str(), ""});
  }
  return out;
}

bool SameHierarchy(const Armature& a, const Armature& b) {
  return a.names == b.names && a.parents == b.parents && a.channel_types == b.channel_types &&
         a.channel_counts == b.channel_counts;
}

// The height of the root above the ankles when standing straight: the
// height of the root above the hip joints (world Y in `pose`) plus the
// lengths of thigh and shin, both legs averaged. `root` is the joint that
// carries the root translation; `thigh`, `knee`, `ankle` hold the two legs'
// joints; `pose` an upright pose (the rest pose, or for Character Creator
// the reference frame: its zero pose is not upright).
double HipHeight(const JointTransforms& pose, int root, const int thigh[2], const int knee[2], const int ankle[2]) {
  double sum = 0;
  for (int leg = 0; leg < 2; ++leg) {
    sum += pose.positions[root].y() - pose.positions[thigh[leg]].y() +
           (pose.positions[knee[leg]] - pose.positions[thigh[leg]]).norm() +
           (pose.positions[ankle[leg]] - pose.positions[knee[leg]]).norm();
  }
  return sum / 2;
}

// A correspondence resolved to joint indices, with each mapped joint's
// constant rest alignment.
struct Mapping {
  std::vector<int> source;              // per canonical joint: source joint, -1 if unmapped
  std::vector<int> aim;                 // per canonical joint: source aim joint, -1 if none
  std::vector<Eigen::Matrix3d> q_inv;   // per canonical joint: Q^-1
  int source_root = -1;
  double scale = 1;                     // canonical hip height per source hip height
};

bool IsDescendant(const Armature& a, int joint, int ancestor) {
  for (int j = a.parents[joint]; j >= 0; j = a.parents[j]) {
    if (j == ancestor) return true;
  }
  return false;
}

// 'X', 'Y', 'Z' -> the unit vector along that axis.
Eigen::Vector3d UnitAxis(char axis) { return Eigen::Vector3d::Unit(axis - 'X'); }

// An orthonormal basis whose first axis is `exact` and whose second lies in
// the plane of `exact` and `other`.
Eigen::Matrix3d AimTwistBasis(const Eigen::Vector3d& exact, const Eigen::Vector3d& other) {
  const Eigen::Vector3d e1 = exact.normalized();
  const Eigen::Vector3d e2 = (other - other.dot(e1) * e1).normalized();
  Eigen::Matrix3d b;
  b << e1, e2, e1.cross(e2);
  return b;
}

// Resolves one row of a correspondence; errors name the joint.
Status ResolveRow(const Armature& from, const JointCorrespondence& c, Convention convention, const std::string& source,
                  int j, Mapping* m) {
  auto missing = [&](const char* joint) {
    return Status::InvalidArgument(source + ": joint " + std::string(joint) + " is missing or not where the " +
                                   std::string(ConventionName(convention)) + " skeleton has it");
  };
  m->source[j] = from.FindJoint(c.source);
  if (m->source[j] < 0) return missing(c.source);
  if (c.aim[0]) {
    m->aim[j] = from.FindJoint(c.aim);
    if (m->aim[j] < 0 || !IsDescendant(from, m->aim[j], m->source[j])) return missing(c.aim);
  }
  return Status::Ok();
}

// The alignment Q^-1 of canonical joint j driven with row c (see
// retarget.h): the source's aim in the source joint's own frame (`pose`: the
// source armature posed by a reference row) against the canonical aim at rest
// (`rest_to`), and about it the row's twist axes.
Eigen::Matrix3d RowAlignment(const JointCorrespondence& c, int j, int aim, const JointTransforms& pose,
                             const JointTransforms& rest_to, const Mapping& m) {
  const Eigen::Vector3d u_source =
      pose.rotations[m.source[j]].transpose() * (pose.positions[m.aim[j]] - pose.positions[m.source[j]]);
  const Eigen::Vector3d u_canonical =
      c.aim_along_parent ? Eigen::Vector3d(rest_to.positions[j] - rest_to.positions[CanonicalArmature().parents[j]])
                         : Eigen::Vector3d(rest_to.positions[aim] - rest_to.positions[j]);
  if (u_source.norm() < 1e-9 || u_canonical.norm() < 1e-9) return Eigen::Matrix3d::Identity();
  if (!c.twist_axis) return Eigen::Quaterniond::FromTwoVectors(u_source, u_canonical).toRotationMatrix().transpose();
  return AimTwistBasis(u_source, UnitAxis(c.twist_axis)) *
         AimTwistBasis(u_canonical, UnitAxis(c.canonical_twist_axis)).transpose();
}

// `reference` poses the source armature for measuring the aims in each
// source joint's frame: the zero row for the conventions whose
// zero pose is their rest pose (there the result is the rest directions'),
// a frame of the motion for Character Creator (constant joint-orient
// rotations such as the pelvis' only show in the frames).
Result<Mapping> BuildMapping(const Armature& from, Convention convention, const std::string& source,
                             const double* reference) {
  const Armature& to = CanonicalArmature();
  const int n = to.joint_count();
  Mapping m;
  m.source.assign(n, -1);
  m.aim.assign(n, -1);
  m.q_inv.assign(n, Eigen::Matrix3d::Identity());
  std::vector<const JointCorrespondence*> row(n, nullptr);
  for (const JointCorrespondence& c : Correspondence(convention)) {
    const int j = canonical::Joint(c.canonical);
    MOCAPNET_RETURN_IF_ERROR(ResolveRow(from, c, convention, source, j, &m));
    row[j] = &c;
  }
  m.source_root = m.source[0];
  const std::vector<double> zeros_to(to.channel_count(), 0.0);
  JointTransforms rest_to, posed_from;
  ForwardKinematics(to, zeros_to.data(), &rest_to);
  ForwardKinematics(from, reference, &posed_from);
  for (int j = 0; j < n; ++j) {
    const int parent = to.parents[j];
    if (parent >= 0) {  // no aim: the parent's alignment, less the source's rest rotation relative to it
      m.q_inv[j] = (row[j] ? AxisRotation(ChannelType::kXrotation, -row[j]->rest_x_degrees) : Eigen::Matrix3d::Identity()) *
                   m.q_inv[parent];
    }
    const int aim = row[j] && row[j]->canonical_aim ? canonical::Joint(row[j]->canonical_aim) : CanonicalAim(j);
    if (m.aim[j] < 0 || aim < 0) continue;
    m.q_inv[j] = RowAlignment(*row[j], j, aim, posed_from, rest_to, m);
  }
  const int thigh[2] = {canonical::Joint("rThigh"), canonical::Joint("lThigh")};
  const int knee[2] = {canonical::Joint("rShin"), canonical::Joint("lShin")};
  const int ankle[2] = {canonical::Joint("rFoot"), canonical::Joint("lFoot")};
  const int from_thigh[2] = {m.source[thigh[0]], m.source[thigh[1]]};
  const int from_knee[2] = {m.source[knee[0]], m.source[knee[1]]};
  const int from_ankle[2] = {m.source[ankle[0]], m.source[ankle[1]]};
  const double from_height = HipHeight(posed_from, m.source_root, from_thigh, from_knee, from_ankle);
  if (from_height < 1e-9) return Status::InvalidArgument(source + ": the legs have zero length");
  m.scale = HipHeight(rest_to, 0, thigh, knee, ankle) / from_height;
  return m;
}

void RetargetFrame(const Armature& from, const Mapping& m, const double* in, JointTransforms* scratch,
                   std::vector<Eigen::Matrix3d>* world, double* out) {
  const Armature& to = CanonicalArmature();
  ForwardKinematics(from, in, scratch);
  const std::vector<Eigen::Matrix3d>& ws = scratch->rotations;
  for (int j = 0; j < to.joint_count(); ++j) {
    if (to.is_end_site[j]) continue;
    const int parent = to.parents[j];
    if (m.source[j] < 0) {  // at rest: the rotation channels stay exactly zero
      (*world)[j] = parent < 0 ? Eigen::Matrix3d::Identity() : (*world)[parent];
      continue;
    }
    const Eigen::Matrix3d w = ws[m.source[j]] * m.q_inv[j];
    (*world)[j] = w;
    SetLocalRotation(to, j, parent < 0 ? w : Eigen::Matrix3d((*world)[parent].transpose() * w), out);
  }
  const Eigen::Vector3d root = m.scale * scratch->positions[m.source_root] - to.offsets[0];
  for (int k = 0; k < 3; ++k) out[to.FindChannel(0, static_cast<ChannelType>(k))] = root[k];
}

}  // namespace

std::string_view ConventionName(Convention convention) {
  switch (convention) {
    case Convention::kCanonical: return "daz";
    case Convention::kCgspeedMotionBuilder: return "cgspeed-mb";
    case Convention::kCgspeed3dsMax: return "cgspeed-max";
    case Convention::kAsfAmc: return "cmu-asf";
    case Convention::kCharacterCreator: return "cc";
  }
  return "?";
}

const std::vector<JointCorrespondence>& Correspondence(Convention convention) {
  static const std::vector<JointCorrespondence> identity = BuildIdentity();
  switch (convention) {
    case Convention::kCgspeedMotionBuilder: return kMotionBuilder;
    case Convention::kCgspeed3dsMax: return k3dsMax;
    case Convention::kAsfAmc: return kAsf;
    case Convention::kCharacterCreator: return kCharacterCreator;
    case Convention::kCanonical: break;
  }
  return identity;
}

bool DrivesJoint(Convention convention, int canonical_joint) {
  const std::string& name = CanonicalArmature().names[canonical_joint];
  const std::vector<JointCorrespondence>& table = Correspondence(convention);
  return std::any_of(table.begin(), table.end(), [&](const JointCorrespondence& e) { return name == e.canonical; });
}

int CanonicalAim(int canonical_joint) {
  const std::string& name = CanonicalArmature().names[canonical_joint];
  for (const auto& [joint, aim] : kCanonicalBones) {
    if (name == joint) return canonical::Joint(aim);
  }
  return -1;
}

Result<Convention> DetectConvention(const Armature& armature, const std::string& source) {
  if (SameHierarchy(armature, CanonicalArmature())) return Convention::kCanonical;
  for (Convention c : kAllConventions) {
    if (c == Convention::kCanonical) continue;
    const std::vector<JointCorrespondence>& table = Correspondence(c);
    const bool all = std::all_of(table.begin(), table.end(), [&](const JointCorrespondence& e) {
      return armature.FindJoint(e.source) >= 0 && (!e.aim[0] || armature.FindJoint(e.aim) >= 0);
    });
    if (all) return c;
  }
  return Status::InvalidArgument(source + ": the joint names match no known skeleton convention (daz, cgspeed-mb, "
                                          "cgspeed-max, cmu-asf, cc)");
}

Result<Motion> RetargetToCanonical(const Motion& motion, const std::string& source) {
  Result<Convention> convention = DetectConvention(motion.armature, source);
  if (!convention.ok()) return convention.status();
  const std::vector<double> zeros(motion.armature.channel_count(), 0.0);
  const bool posed_reference = *convention == Convention::kCharacterCreator && motion.frame_count() > 0;
  Result<Mapping> mapping =
      BuildMapping(motion.armature, *convention, source, posed_reference ? motion.frames.row(0).data() : zeros.data());
  if (!mapping.ok()) return mapping.status();
  Motion out;
  out.armature = CanonicalArmature();
  out.frame_time = motion.frame_time;
  out.frames = MotionMatrix::Zero(motion.frame_count(), canonical::kChannelCount);
  JointTransforms scratch;
  std::vector<Eigen::Matrix3d> world(out.armature.joint_count());
  for (int f = 0; f < motion.frame_count(); ++f) {
    RetargetFrame(motion.armature, *mapping, motion.frames.row(f).data(), &scratch, &world, out.frames.row(f).data());
  }
  return out;
}

bool StartsWithTPose(const Motion& motion) {
  if (motion.frame_count() == 0 || motion.armature.joint_count() == 0) return false;
  const Armature& a = motion.armature;
  bool any = false;
  for (int k = 0; k < a.channel_counts[0]; ++k) {
    const int c = a.first_channel[0] + k;
    if (!IsRotation(a.channel_types[c])) continue;
    any = true;
    if (motion.frames(0, c) != 0.0) return false;
  }
  return any;
}

bool StartsWithRestPoseJump(const Motion& motion) {
  if (motion.frame_count() < 3) return false;
  const Armature& a = motion.armature;
  auto change = [&](int f) {
    double sum = 0;
    for (int c = 0; c < a.channel_count(); ++c) {
      if (IsRotation(a.channel_types[c])) sum += std::fabs(std::remainder(motion.frames(f + 1, c) - motion.frames(f, c), 360.0));
    }
    return sum;
  };
  const double first = change(0);
  return first > 200.0 && first > 5.0 * change(1);
}

Result<CanonicalClip> ReadCanonicalClip(const std::string& path, const std::string& asf_path) {
  Result<Motion> motion = Status::Internal("unread");
  const bool amc = std::filesystem::path(path).extension() == ".amc";
  if (amc) {
    std::string asf = asf_path;
    if (asf.empty()) {
      MOCAPNET_ASSIGN_OR_RETURN(asf, FindAsfFor(path));
    }
    motion = ReadAmcFile(path, asf);
  } else {
    motion = ReadBvhFile(path);
  }
  if (!motion.ok()) return motion.status();
  Result<Convention> convention = DetectConvention(motion->armature, path);
  if (!convention.ok()) return convention.status();
  // cgspeed prepends its T-pose to BVH files only.
  const bool rest_first = *convention == Convention::kCharacterCreator ? StartsWithRestPoseJump(*motion)
                                                                        : !amc && StartsWithTPose(*motion);
  CanonicalClip clip{Motion{}, *convention, rest_first};
  if (*convention == Convention::kCanonical) {
    clip.motion = std::move(*motion);
    clip.motion.armature = CanonicalArmature();
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      if (!IsRotation(clip.motion.armature.channel_types[c])) clip.motion.frames.col(c) *= canonical::kMillimetresPerDazUnit;
    }
    return clip;
  }
  MOCAPNET_ASSIGN_OR_RETURN(clip.motion, RetargetToCanonical(*motion, path));
  return clip;
}

namespace {

// Agreement::local_rotation_degrees of candidate frame i against reference
// frame i + offset.
std::vector<std::pair<std::string, double>> LocalRotationDifferences(const Motion& reference,
                                                                     const Motion& candidate, int offset) {
  const Armature& a = CanonicalArmature();
  std::vector<std::pair<std::string, double>> out;
  for (const auto& [joint, aim] : kCanonicalBones) {
    const int j = canonical::Joint(joint);
    std::vector<double> degrees;
    for (int i = std::max(0, -offset); i < candidate.frame_count() && i + offset < reference.frame_count(); ++i) {
      const Eigen::Matrix3d d = LocalRotation(a, j, candidate.frames.row(i).data()).transpose() *
                                LocalRotation(a, j, reference.frames.row(i + offset).data());
      degrees.push_back(Eigen::AngleAxisd(d).angle() * 180 / M_PI);
    }
    if (degrees.empty()) continue;
    std::nth_element(degrees.begin(), degrees.begin() + degrees.size() / 2, degrees.end());
    out.emplace_back(joint, degrees[degrees.size() / 2]);
  }
  return out;
}

}  // namespace

Result<Agreement> CompareCanonicalMotions(const Motion& reference, const Motion& candidate, int max_offset) {
  using Joints = Eigen::Matrix<double, 3, kEvalJointCount>;
  auto positions = [](const Motion& m) {
    std::vector<Joints> out(m.frame_count());
    JointTransforms pose;
    for (int f = 0; f < m.frame_count(); ++f) {
      ForwardKinematics(CanonicalArmature(), m.frames.row(f).data(), &pose);
      out[f] = EvalJointPositions(pose);
    }
    return out;
  };
  const std::vector<Joints> ref = positions(reference), cand = positions(candidate);
  // Per-frame errors of candidate frame i against reference frame i + offset
  // over the overlap.
  Eigen::Matrix<double, 1, kEvalJointCount> per_joint = Eigen::Matrix<double, 1, kEvalJointCount>::Zero();
  auto errors = [&](int offset) {
    std::vector<double> e;
    per_joint.setZero();
    for (int i = std::max(0, -offset); i < static_cast<int>(cand.size()) && i + offset < static_cast<int>(ref.size());
         ++i) {
      const JointErrors frame = ProcrustesError(cand[i], ref[i + offset]);
      e.push_back(frame.mean);
      per_joint += frame.per_joint;
    }
    return e;
  };
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 1e300 : s / v.size();
  };
  int best = 0;
  double best_mean = 1e300;
  for (int offset = -max_offset; offset <= max_offset; ++offset) {
    const double m = mean(errors(offset));
    if (m < best_mean) best_mean = m, best = offset;
  }
  std::vector<double> e = errors(best);
  if (e.empty()) return Status::InvalidArgument("the motions do not overlap at any offset within +-" + std::to_string(max_offset));
  Agreement a;
  a.frames = static_cast<int>(e.size());
  a.offset = best;
  a.mean_mm = mean(e);
  for (int k = 0; k < kEvalJointCount; ++k) a.per_joint_mm.push_back(per_joint[k] / e.size());
  a.local_rotation_degrees = LocalRotationDifferences(reference, candidate, best);
  std::sort(e.begin(), e.end());
  a.median_mm = e[e.size() / 2];
  a.p95_mm = e[std::min(e.size() - 1, static_cast<size_t>(0.95 * e.size()))];
  a.max_mm = e.back();
  return a;
}

}  // namespace mocapnet
