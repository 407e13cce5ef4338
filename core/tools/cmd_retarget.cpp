// mocapnet retarget: CMU motion of any convention -> canonical BVH, and the
// agreement of two conventions' copies of one trial.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "mocapnet/offline/evaluate.h"
#include "mocapnet/offline/retarget.h"

namespace mocapnet::tools {

namespace {

// The clip without its added rest-pose frame, for comparing motion.
Motion MotionFrames(const CanonicalClip& clip) {
  Motion m = clip.motion;
  if (clip.tpose_first && m.frame_count() > 1) m.frames = MotionMatrix(m.frames.bottomRows(m.frame_count() - 1));
  return m;
}

// `m` at `frame_time`: every k-th frame where k is the whole ratio of the
// rates (a 120 fps copy compared with a 60 fps one keeps every other frame).
Motion AtFrameTime(const Motion& m, double frame_time) {
  const int k = static_cast<int>(std::lround(frame_time / m.frame_time));
  if (k <= 1) return m;
  Motion out = m;
  out.frame_time = m.frame_time * k;
  out.frames = MotionMatrix((m.frame_count() + k - 1) / k, m.frames.cols());
  for (int f = 0; f < out.frames.rows(); ++f) out.frames.row(f) = m.frames.row(f * k);
  return out;
}

}  // namespace

int RunRetarget(const std::vector<std::string>& argv) {
  Args args("mocapnet retarget --from FILE [--asf FILE.asf] (-o out.bvh | --compare REFERENCE.bvh)",
            "Reads CMU motion in any known skeleton convention (daz-friendly, cgspeed Motionbuilder- or\n"
            "3dsMax-friendly BVH, iClone / Character Creator BVH, or ASF/AMC), detected from its joint names, and retargets it to the\n"
            "canonical armature (millimetres). -o writes it as BVH, every frame kept. --compare prints\n"
            "how far its body joints are from another copy of the same trial (MPJPE after a per-frame\n"
            "similarity alignment, over the 15 evaluation joints), both without cgspeed's added T-pose\n"
            "frame, at the frame offset that fits best (a copy at a higher frame rate is compared at the\n"
            "other's, e.g. every other frame of a 120 fps copy against a 60 fps one).");
  args.Option("--from", 1, "", "motion file: .bvh (any convention) or .amc")
      .Option("--asf", 1, "", "skeleton of an .amc file (default: <subject>.asf beside it)")
      .Option("-o", 1, "", "output canonical BVH file (written atomically)")
      .Option("--compare", 1, "", "reference copy of the same trial (any convention, usually daz-friendly)")
      .Option("--max-offset", 1, "5", "with --compare: largest frame offset tried between the two copies")
      .Option("--per-joint", 0, "", "with --compare: also print the mean error of each evaluation joint and how far\n"
                          "each bone's rotation relative to its parent differs (a twist shows only there)");
  if (int code = ParseOrExit("retarget", &args, argv); code >= 0) return code;
  if (!args.Has("--from")) return Fail("retarget", Status::InvalidArgument("--from FILE is required"));
  if (!args.Has("-o") && !args.Has("--compare")) {
    return Fail("retarget", Status::InvalidArgument("give -o out.bvh, --compare REFERENCE.bvh or both"));
  }
  Result<int> max_offset = args.Integer("--max-offset", 0, 100000);
  if (!max_offset.ok()) return Fail("retarget", max_offset.status());
  const std::string from = args.Get("--from");
  if (args.Has("--asf") && std::filesystem::path(from).extension() != ".amc") {
    return Fail("retarget", Status::InvalidArgument("--asf is for .amc files; " + from + " is not one"));
  }
  Result<CanonicalClip> clip = ReadCanonicalClip(from, args.Get("--asf"));
  if (!clip.ok()) return Fail("retarget", clip.status());
  if (args.Has("-o")) {
    if (Status s = WriteBvhFile(args.Get("-o"), clip->motion); !s.ok()) return Fail("retarget", s);
    std::printf("%s (%s): %d frames -> %s\n", from.c_str(), std::string(ConventionName(clip->convention)).c_str(),
                clip->motion.frame_count(), args.Get("-o").c_str());
  }
  if (args.Has("--compare")) {
    const std::string reference_path = args.Get("--compare");
    Result<CanonicalClip> reference = ReadCanonicalClip(reference_path);
    if (!reference.ok()) return Fail("retarget", reference.status());
    const Motion candidate = MotionFrames(*clip);
    Result<Agreement> a = CompareCanonicalMotions(AtFrameTime(MotionFrames(*reference), candidate.frame_time),
                                                  candidate, *max_offset);
    if (!a.ok()) return Fail("retarget", a.status().WithContext(from + " vs " + reference_path));
    std::printf("%s (%s) vs %s (%s): %d frames, offset %d: MPJPE-PA mean %.1f mm, median %.1f, p95 %.1f, max %.1f\n",
                from.c_str(), std::string(ConventionName(clip->convention)).c_str(), reference_path.c_str(),
                std::string(ConventionName(reference->convention)).c_str(), a->frames, a->offset, a->mean_mm,
                a->median_mm, a->p95_mm, a->max_mm);
    if (args.Has("--per-joint")) {
      for (size_t k = 0; k < a->per_joint_mm.size(); ++k) {
        std::printf("  %-9s %6.1f mm\n", EvalJointName(static_cast<int>(k)), a->per_joint_mm[k]);
      }
      std::printf("rotation relative to the parent, median difference:\n");
      for (const auto& [joint, degrees] : a->local_rotation_degrees) {
        std::printf("  %-9s %6.1f deg\n", joint.c_str(), degrees);
      }
    }
  }
  return 0;
}

}  // namespace mocapnet::tools
