// mocapnet limits: the per-channel ranges of the training motion, the
// refinement's bounds (mocapnet/refine.h, ChannelLimits).
#include <cmath>
#include <cstdio>
#include <fstream>

#include "commands.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/refine.h"

namespace mocapnet::tools {

namespace {

// A channel whose values span less than this never varied in training (the
// networks' own threshold is a standard deviation of 0.05 degrees).
constexpr double kConstantSpanDegrees = 0.05;

ChannelLimits RangesOf(const MotionMatrix& poses, double margin) {
  ChannelLimits limits;
  const Armature& a = CanonicalArmature();
  for (int k = 0; k < a.channel_count(); ++k) {
    if (!IsRotation(a.channel_types[k]) || poses.rows() == 0) continue;
    const double lo = poses.col(k).minCoeff(), hi = poses.col(k).maxCoeff();
    if (hi - lo < kConstantSpanDegrees) {
      limits.lower[k] = limits.upper[k] = 0.5 * (lo + hi);
    } else {
      limits.lower[k] = std::max(-360.0, lo - margin);
      limits.upper[k] = std::min(360.0, hi + margin);
    }
  }
  return limits;
}

}  // namespace

int RunLimits(const std::vector<std::string>& argv) {
  Args args("mocapnet limits (--data ROOT [--split LIST] | --bvh FILES) -o OUT.json [options]",
            "Writes the range of every canonical rotation channel over the training motion, widened by\n"
            "--margin degrees (channels that never vary stay fixed, but for the fingers' bending ranges of\n"
            "WithFingerRanges): the bounds the refinement keeps each channel in (models/channel-limits.json;\n"
            "mocapnet/refine.h).");
  AddMotionOptions(&args, "train");
  args.Option("--margin", 1, "5", "degrees added on each side of a varying channel's range")
      .Option("-o", 1, "", "output JSON file");
  if (int code = ParseOrExit("limits", &args, argv); code >= 0) return code;
  if (!args.Has("-o")) return Fail("limits", Status::InvalidArgument("-o is required"));
  Result<double> margin = args.Number("--margin", 0, 90);
  if (!margin.ok()) return Fail("limits", margin.status());
  Result<PoseLibrary> motion = LoadMotion(args);
  if (!motion.ok()) return Fail("limits", motion.status());
  if (motion->pose_count() == 0) return Fail("limits", Status::InvalidArgument("no poses in the motion given"));
  const std::string source = std::to_string(motion->pose_count()) + " poses of " +
                             std::to_string(motion->clip_names.size()) + " files (" +
                             (args.Has("--data") ? args.Get("--split") + " " + args.Get("--which") : "--bvh") +
                             ", stride " + args.Get("--stride") + ")";
  const ChannelLimits limits = WithFingerRanges(RangesOf(motion->poses, *margin));
  std::ofstream out(args.Get("-o"), std::ios::binary);
  out << FormatChannelLimitsJson(limits, *margin, source);
  if (!out) return Fail("limits", Status::Internal(args.Get("-o") + ": cannot write"));
  int refined = 0;
  for (int k = 0; k < canonical::kChannelCount; ++k) refined += limits.Refined(k);
  std::printf("%s: %d of %d rotation channels vary; %s\n", args.Get("-o").c_str(), refined,
              canonical::kChannelCount - 3, source.c_str());
  return 0;
}

}  // namespace mocapnet::tools
