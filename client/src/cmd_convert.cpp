// mocapnet-client convert: keypoint files -> BVH, estimated by a server.
#include <chrono>
#include <cstdio>

#include "cli.h"
#include "mocapnet/client/remote.h"

namespace mocapnet::client::cli {

namespace {

void ShowConverted(int answered, int total) {
  const int width = 40, filled = total ? width * answered / total : width;
  std::fprintf(stderr, "\r%-*s| %d/%d frames converted", width, std::string(filled, '=').c_str(), answered, total);
  if (answered == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace

int RunConvert(const std::vector<std::string>& argv) {
  tools::Args args("mocapnet-client convert --server URL --from PATH --size W H -o OUT.bvh [options]",
                   "Sends 2D keypoints to a mocapnet-server and writes the complete BVH it returns: the same\n"
                   "file, byte for byte, as 'mocapnet convert' writes locally with the server's model.\n"
                   "Frames go in numbered batches into one session, several batches in flight.");
  AddSessionJobOptions(&args, {"http://127.0.0.1:8080", "30", "frame rate of the output BVH", "4",
                               "requests in flight at once", "offline", "on", "on", "auto"});  // as mocapnet convert
  args.Option("--batch", 1, "64", "frames per request");
  if (int code = ParseOrExit("convert", &args, argv); code >= 0) return code;
  const auto start = std::chrono::steady_clock::now();
  Result<SessionJob> job = ReadSessionJob(args);
  Result<int> batch = args.Integer("--batch", 1, 100000);
  for (const Status& s : {job.status(), batch.status()}) {
    if (!s.ok()) return Fail("convert", s);
  }
  ConvertOptions options{job->session, *batch, job->depth, nullptr};
  if (ShowsProgress(args)) options.progress = ShowConverted;
  Result<std::string> bvh = ConvertRemotely(job->endpoint, job->client, job->frames, options);
  if (!bvh.ok()) return Fail("convert", bvh.status());
  if (Status s = WriteFileAtomically(job->out, *bvh); !s.ok()) return Fail("convert", s);
  if (!args.Has("--quiet")) {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s: %zu frames (+ T-pose) converted by %s in %.2f s (%.0f frames/s)\n", job->out.c_str(),
                job->frames.size(), job->endpoint.url.c_str(), seconds, job->frames.size() / std::max(1e-9, seconds));
  }
  return 0;
}

}  // namespace mocapnet::client::cli
