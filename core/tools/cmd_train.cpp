// mocapnet train: trains the orientation encoder and the class ensembles of
// one lambda and writes the model directory.
#include <chrono>
#include <cstdio>
#include <ctime>

#include "commands.h"
#include "model_options.h"
#include "mocapnet/offline/ensemble_trainer.h"

namespace mocapnet::tools {

namespace {

Status ReadTrainingOptions(const Args& args, EnsembleTrainingOptions* o) {
  Result<double> lambda = args.Number("--lambda", 0.25, kMaxLambda);  // below 0.25 the networks grow past training budgets
  Result<double> minutes = args.Number("--minutes", 0.01, 10000);
  Result<double> a_minutes = args.Number("--orientation-minutes", 0.01, 10000);
  Result<int> epochs = args.Integer("--epochs", 1, 100000);
  Result<int> batch = args.Integer("--batch", 1, 65536);
  Result<double> lr = args.Number("--lr", 1e-8, 1);
  Result<int> classes = args.Integer("--classes", 1, 12);
  Result<int> seed = args.Integer("--seed", 0, 2147483647);
  Result<int> threads = args.Integer("--threads", 1, 256);
  Result<int> samples = args.Integer("--samples-per-epoch", 0, 2000000000);
  Result<int> validation = args.Integer("--validation-samples", 16, 10000000);
  Result<double> noise = args.Number("--noise", 0, 200);
  Result<double> drop = args.Number("--drop", 0, 0.9);
  Result<double> min_delta = args.Number("--min-delta", 0, 1);
  Result<int> patience = args.Integer("--patience", 1, 1000);
  Result<double> plateau = args.Number("--lr-plateau", 0.01, 1);
  for (const Status& s : {lambda.status(), minutes.status(), a_minutes.status(), epochs.status(), batch.status(),
                          lr.status(), classes.status(), seed.status(), threads.status(), samples.status(),
                          validation.status(), noise.status(), drop.status(), min_delta.status(), patience.status(), plateau.status()}) {
    MOCAPNET_RETURN_IF_ERROR(s);
  }
  const std::string optimizer = args.Get("--optimizer");
  if (optimizer == "adam") {
    o->optimizer = offline::TrainerOptions::Adam(static_cast<float>(*lr));
  } else if (optimizer == "rmsprop") {
    o->optimizer = offline::TrainerOptions::Paper();
    o->optimizer.learning_rate = static_cast<float>(*lr);
  } else {
    return Status::InvalidArgument("--optimizer must be adam or rmsprop, got '" + optimizer + "'");
  }
  o->optimizer.num_threads = *threads;
  o->lambda = *lambda;
  o->minutes_per_group = *minutes;
  o->orientation_minutes = *a_minutes;
  o->max_epochs = *epochs;
  o->batch = *batch;
  o->classes = *classes;
  o->samples_per_epoch = *samples;
  o->validation_samples = *validation;
  o->generator.seed = static_cast<std::uint64_t>(*seed);
  o->generator.max_noise_pixels = *noise;
  o->generator.drop_probability = *drop;
  o->warm_start = !args.Has("--no-warm-start");
  o->early_stopping.min_delta = *min_delta;
  o->early_stopping.patience = *patience;
  o->lr_plateau_factor = *plateau;
  o->orientation_from = args.Get("--orientation-from");
  o->init_from = args.Get("--init-from");
  const std::string augmentation = args.Get("--augmentation");
  if (augmentation != "detectors" && augmentation != "none") {
    return Status::InvalidArgument("--augmentation must be detectors or none, got '" + augmentation + "'");
  }
  o->generator.augmentation.enabled = augmentation == "detectors";
  const std::string encoding = args.Get("--angle-encoding");
  if (encoding != "sincos" && encoding != "degrees") {
    return Status::InvalidArgument("--angle-encoding must be sincos or degrees, got '" + encoding + "'");
  }
  o->angle_encoding = encoding == "degrees" ? AngleEncoding::kDegrees : AngleEncoding::kSinCos;
  o->checkpoint_dir = args.Has("--checkpoints") ? args.Get("--checkpoints") : args.Get("--out") + "/checkpoints";
  return Status::Ok();
}

}  // namespace

int RunTrain(const std::vector<std::string>& argv) {
  Args args("mocapnet train (--data ROOT | --bvh FILES | --procedural N) --lambda L --out DIR [options]",
            "Trains the orientation encoder (class A, lambda 0.8) and one ensemble per heading class for\n"
            "lambda L, then writes DIR/manifest.json and the weight files. Progress goes to standard\n"
            "error, one line per epoch. Checkpoints are written after every epoch; running the same\n"
            "command again resumes where it stopped. With --data the validation motion is the split's\n"
            "validation part; with --bvh or --procedural it is the training motion itself.");
  AddMotionOptions(&args, "train");
  args.Option("--lambda", 1, LambdaText(kDefaultLambda), "encoder size parameter (smaller = larger networks)")
      .Option("--out", 1, "", "model directory to write, e.g. models/lambda-1.0")
      .Option("--minutes", 1, "30", "time budget of each class ensemble, minutes")
      .Option("--orientation-minutes", 1, "10", "time budget of the orientation encoder, minutes")
      .Option("--epochs", 1, "30", "maximum epochs per network group")
      .Option("--batch", 1, "256", "mini-batch size")
      .Option("--optimizer", 1, "adam", "adam or rmsprop (the paper's)")
      .Option("--lr", 1, "0.001", "learning rate (the paper: rmsprop 0.000025 with batch 20)")
      .Option("--classes", 1, "2", "heading classes (2 = the paper's B and C)")
      .Option("--samples-per-epoch", 1, "0", "samples per epoch (0 = every pose 3 times)")
      .Option("--validation-samples", 1, "4096", "validation samples per group")
      .Option("--noise", 1, "10", "maximum pixel noise sigma per 1920 px of width")
      .Option("--drop", 1, "0.05", "probability of dropping a visible joint")
      .Option("--min-delta", 1, "0.001", "early stopping: smallest validation-loss improvement that counts")
      .Option("--patience", 1, "5", "early stopping: epochs without such an improvement before an encoder stops")
      .Option("--lr-plateau", 1, "0.5", "multiply the learning rate by this after 2 epochs without a 1 % drop\n"
              "                          of the validation loss (1 = constant rate)")
      .Option("--seed", 1, "1", "random seed")
      .Option("--threads", 1, "2", "trainer threads")
      .Option("--checkpoints", 1, "", "checkpoint directory (default: OUT/checkpoints)")
      .Option("--no-warm-start", 0, "", "start every class from random weights")
      .Option("--orientation-from", 1, "", "reuse the orientation encoder of this model directory")
      .Option("--init-from", 1, "", "fine-tune: start every group from this model directory's weights and\n"
              "                          input statistics (same lambda and channels)")
      .Option("--augmentation", 1, "detectors", "detectors (missing hands, feet, face; guessed hidden joints;\n"
              "                          lenses 40-90 deg; body proportions +-12 %; near and far people:\n"
              "                          offline/dataset.h DetectorAugmentation) or none")
      .Option("--angle-encoding", 1, "sincos", "sincos (the product) or degrees (a measurement of the wrap's\n"
              "                          cost: trains and reports, writes no model)");
  if (int code = ParseOrExit("train", &args, argv); code >= 0) return code;
  if (!args.Has("--out")) return Fail("train", Status::InvalidArgument("--out DIR is required"));
  EnsembleTrainingOptions options;
  if (Status s = ReadTrainingOptions(args, &options); !s.ok()) return Fail("train", s);
  Result<PoseLibrary> train = LoadMotion(args, "train");
  if (!train.ok()) return Fail("train", train.status());
  Result<PoseLibrary> validation = args.Has("--data") ? LoadMotion(args, "validation") : train;
  if (!validation.ok()) return Fail("train", validation.status());
  options.progress = [](const std::string& line) {
    const std::time_t now = std::time(nullptr);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%H:%M:%S", std::localtime(&now));
    std::fprintf(stderr, "[%s] %s\n", stamp, line.c_str());
  };
  Result<std::shared_ptr<const PoseModel>> model = TrainPoseModel(*train, *validation, options);
  if (!model.ok()) return Fail("train", model.status());
  const std::string out = args.Get("--out");
  if (!*model) {
    std::printf("measurement run (--angle-encoding degrees): no model written\n");
    return 0;
  }
  if (Status s = (*model)->Save(out); !s.ok()) return Fail("train", s);
  std::printf("wrote %s: lambda %.2f, %zu classes, %d angle encoders per class, %lld parameters\n", out.c_str(),
              (*model)->lambda(), (*model)->classes().size(),
              static_cast<int>((*model)->classes()[0].angle_channels.size()),
              static_cast<long long>((*model)->ParameterCount()));
  return 0;
}

}  // namespace mocapnet::tools
