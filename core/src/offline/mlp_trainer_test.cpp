#include "mocapnet/offline/mlp_trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "mocapnet/offline/encoder_net.h"

namespace mocapnet::offline {
namespace {

using internal::EncoderNet;

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / ("mlp_trainer_test_" + name)).string();
}

MlpBankShape Shape(int e, std::vector<int> widths) {
  MlpBankShape s;
  s.num_encoders = e;
  s.widths = std::move(widths);
  return s;
}

bool BitwiseEqual(const MlpBankParameters& a, const MlpBankParameters& b) {
  if (!(a.shape == b.shape)) return false;
  for (size_t l = 0; l < a.weights.size(); ++l) {
    if (std::memcmp(a.weights[l].data(), b.weights[l].data(), a.weights[l].size() * 4) != 0) return false;
    if (std::memcmp(a.biases[l].data(), b.biases[l].data(), a.biases[l].size() * 4) != 0) return false;
  }
  return true;
}

// ------------------------------------------------------------ initialisation

TEST(MlpTrainerTest, LecunNormalTruncatedInit) {
  for (bool corrected : {true, false}) {
    TrainerOptions o;
    o.init_variance_correction = corrected;
    Result<MlpTrainer> t = MlpTrainer::Create(Shape(2, {400, 300, 3}), o);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    const MlpBankParameters p = t->training_parameters();
    for (int l = 0; l < 2; ++l) {
      const double fan_in = l == 0 ? 400 : 300;
      const double s = std::sqrt(1.0 / fan_in) / (corrected ? 0.87962566103423978 : 1.0);
      double sum = 0, sum2 = 0, max_abs = 0;
      for (float w : p.weights[l]) {
        sum += w;
        sum2 += double(w) * w;
        max_abs = std::max(max_abs, std::abs(double(w)));
      }
      const double n = static_cast<double>(p.weights[l].size());
      const double stddev = std::sqrt(sum2 / n - (sum / n) * (sum / n));
      const double expected = corrected ? std::sqrt(1.0 / fan_in) : 0.87962566103423978 * std::sqrt(1.0 / fan_in);
      EXPECT_NEAR(stddev, expected, 0.03 * expected) << l;
      EXPECT_NEAR(sum / n, 0.0, 0.05 * expected);
      EXPECT_LE(max_abs, 2.0 * s * (1 + 1e-6));
      EXPECT_GT(max_abs, 1.9 * s);  // really truncated at 2 s, not narrower
      for (float b : p.biases[l]) EXPECT_EQ(b, 0.0f);
    }
    // Encoders get different streams.
    EXPECT_NE(p.weights[0][0], p.weights[0][400 * 300]);
  }
}

TEST(MlpTrainerTest, RejectsInvalidOptionsAndShapes) {
  TrainerOptions o;
  o.learning_rate = 0;
  EXPECT_FALSE(MlpTrainer::Create(Shape(1, {2, 1}), o).ok());
  o = TrainerOptions();
  o.dropout_rate = 1.0f;
  EXPECT_FALSE(MlpTrainer::Create(Shape(1, {2, 1}), o).ok());
  o = TrainerOptions();
  o.num_threads = 0;
  EXPECT_FALSE(MlpTrainer::Create(Shape(1, {2, 1}), o).ok());
  EXPECT_FALSE(MlpTrainer::Create(Shape(0, {2, 1}), TrainerOptions()).ok());
  EXPECT_TRUE(MlpTrainer::Create(Shape(1, {2, 1}), TrainerOptions()).ok());
}

// ------------------------------------------------------- synthetic regression

// E = 3 encoders, D_in = 4 (x4 is a distractor), D_out = 2:
//   e0: sin(x1) + x2*x3,  x1 - x3
//   e1: cos(x2) * x1,     x3^2 - 0.5
//   e2: sin(x1 + x2),     x2 * x3
struct Synthetic {
  int n;
  std::vector<float> x, y;
  Synthetic(int count, uint32_t seed) : n(count), x(4 * count), y(6 * count) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.5f, 1.5f);
    for (int j = 0; j < n; ++j) {
      float* xi = &x[4 * j];
      for (int k = 0; k < 4; ++k) xi[k] = u(rng);
      const float x1 = xi[0], x2 = xi[1], x3 = xi[2];
      float* yi = &y[6 * j];
      yi[0] = std::sin(x1) + x2 * x3;
      yi[1] = x1 - x3;
      yi[2] = std::cos(x2) * x1;
      yi[3] = x3 * x3 - 0.5f;
      yi[4] = std::sin(x1 + x2);
      yi[5] = x2 * x3;
    }
  }
  ConstMatrixView X(int first = 0, int count = -1) const {
    return {x.data() + 4 * first, 4, count < 0 ? n : count};
  }
  ConstMatrixView Y(int first = 0, int count = -1) const {
    return {y.data() + 6 * first, 6, count < 0 ? n : count};
  }
  // Per-encoder variance of the targets (the MSE of predicting the mean).
  std::vector<double> Variance() const {
    std::vector<double> v(3, 0.0);
    for (int e = 0; e < 3; ++e) {
      for (int o = 0; o < 2; ++o) {
        double s = 0, s2 = 0;
        for (int j = 0; j < n; ++j) {
          const double t = y[6 * j + 2 * e + o];
          s += t;
          s2 += t * t;
        }
        v[e] += (s2 / n - (s / n) * (s / n)) / 2;
      }
    }
    return v;
  }
};

// Trains for `epochs` over `train` in batches of 32 and returns validation MSE.
std::vector<float> TrainSynthetic(MlpTrainer* t, const Synthetic& train, const Synthetic& val,
                                  int epochs) {
  const int batch = 32;
  std::vector<float> loss;
  for (int ep = 0; ep < epochs; ++ep) {
    for (int b0 = 0; b0 + batch <= train.n; b0 += batch) {
      EXPECT_TRUE(t->TrainBatch(train.X(b0, batch), train.Y(b0, batch), &loss).ok());
    }
  }
  std::vector<float> mse;
  EXPECT_TRUE(t->Evaluate(val.X(), val.Y(), &mse).ok());
  return mse;
}

// Threshold: validation MSE below 2% of the target variance for every
// encoder (predicting the mean scores 100%; the variances are 0.4 - 0.9).
constexpr double kFitThreshold = 0.02;

TEST(MlpTrainerTest, RmspropFitsSyntheticRegression) {
  const Synthetic train(4096, 1), val(1024, 2);
  TrainerOptions o = TrainerOptions::Paper();
  o.learning_rate = 1e-3f;  // Keras' default; the paper's 2.5e-5 is for 30 epochs of big data
  o.dropout_rate = 0.0f;
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 32, 32, 32, 2}), o);
  ASSERT_TRUE(t.ok());
  std::vector<float> before;
  ASSERT_TRUE(t->Evaluate(val.X(), val.Y(), &before).ok());
  const std::vector<float> mse = TrainSynthetic(&*t, train, val, 40);
  const std::vector<double> var = val.Variance();
  for (int e = 0; e < 3; ++e) {
    EXPECT_LT(mse[e], kFitThreshold * var[e]) << "encoder " << e << " before " << before[e];
  }
}

TEST(MlpTrainerTest, AdamFitsSyntheticRegression) {
  const Synthetic train(4096, 3), val(1024, 4);
  TrainerOptions o = TrainerOptions::Adam(1e-3f);
  o.dropout_rate = 0.0f;
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 32, 32, 32, 2}), o);
  ASSERT_TRUE(t.ok());
  const std::vector<float> mse = TrainSynthetic(&*t, train, val, 40);
  const std::vector<double> var = val.Variance();
  for (int e = 0; e < 3; ++e) EXPECT_LT(mse[e], kFitThreshold * var[e]) << "encoder " << e;
}

TEST(MlpTrainerTest, AdamWithAlphaDropoutStillFits) {
  const Synthetic train(4096, 5), val(1024, 6);
  TrainerOptions o = TrainerOptions::Adam(1e-3f);  // dropout 0.2
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 64, 64, 64, 2}), o);
  ASSERT_TRUE(t.ok());
  const std::vector<float> mse = TrainSynthetic(&*t, train, val, 40);
  const std::vector<double> var = val.Variance();
  // Dropout regularises a noiseless problem, so the bar is looser (10%).
  for (int e = 0; e < 3; ++e) EXPECT_LT(mse[e], 0.10 * var[e]) << "encoder " << e;
}

TEST(MlpTrainerTest, ExportedBankEqualsEvalModeForward) {
  for (AlphaDropoutEval mode : {AlphaDropoutEval::kExpectation, AlphaDropoutEval::kIdentity}) {
    const Synthetic train(1024, 7), val(300, 8);
    TrainerOptions o = TrainerOptions::Adam();  // dropout 0.2
    o.alpha_dropout_eval = mode;
    Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 32, 32, 32, 2}), o);
    ASSERT_TRUE(t.ok());
    const std::vector<float> mse = TrainSynthetic(&*t, train, val, 5);
    if (mode == AlphaDropoutEval::kIdentity) {
      EXPECT_EQ(t->eval_dropout_scale(), 1.0);
      EXPECT_TRUE(BitwiseEqual(t->parameters(), t->training_parameters()));
    } else {
      EXPECT_NEAR(t->eval_dropout_scale(), 0.70312287, 1e-7);
      EXPECT_FALSE(BitwiseEqual(t->parameters(), t->training_parameters()));
      // parameters() is the training weights with layers 1..K scaled by s.
      const MlpBankParameters a = t->parameters(), b = t->training_parameters();
      const float s = static_cast<float>(t->eval_dropout_scale());
      EXPECT_EQ(a.weights[0], b.weights[0]);
      EXPECT_EQ(a.weights[2][5], b.weights[2][5] * s);
      EXPECT_EQ(a.biases[2], b.biases[2]);
    }
    Result<MlpBank> bank = t->ExportBank();
    ASSERT_TRUE(bank.ok());
    std::vector<float> a(6 * val.n), b(6 * val.n);
    MlpBank::Workspace ws;
    ASSERT_TRUE(bank->Forward(val.X(), {a.data(), 6, val.n}, &ws).ok());
    ASSERT_TRUE(t->Predict(val.X(), {b.data(), 6, val.n}).ok());
    double sse[3] = {0, 0, 0};
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_NEAR(a[i], b[i], 1e-5 * (1 + std::abs(b[i]))) << i;
      const double err = double(a[i]) - val.y[i];
      sse[(i % 6) / 2] += err * err;
    }
    for (int e = 0; e < 3; ++e) EXPECT_NEAR(sse[e] / (2 * val.n), mse[e], 1e-4 * mse[e]);
  }
}

// The training loss is computed with random alpha-dropout masks: without
// dropout it equals the evaluation loss; with it, it differs from it and
// from call to call (fresh masks each step).
TEST(MlpTrainerTest, TrainingLossUsesFreshDropoutMasks) {
  const Synthetic d(256, 9);
  for (float rate : {0.0f, 0.2f}) {
    TrainerOptions o = TrainerOptions::Paper();
    o.dropout_rate = rate;
    o.learning_rate = 1e-30f;  // the weights effectively stay put
    Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 32, 32, 32, 2}), o);
    ASSERT_TRUE(t.ok());
    std::vector<float> eval, l1, l2;
    ASSERT_TRUE(t->Evaluate(d.X(), d.Y(), &eval).ok());
    ASSERT_TRUE(t->TrainBatch(d.X(), d.Y(), &l1).ok());
    ASSERT_TRUE(t->TrainBatch(d.X(), d.Y(), &l2).ok());
    for (int e = 0; e < 3; ++e) {
      if (rate == 0.0f) {
        EXPECT_NEAR(l1[e], eval[e], 1e-6 * eval[e]);
        EXPECT_EQ(l1[e], l2[e]);
      } else {
        EXPECT_GT(std::abs(l1[e] - eval[e]), 1e-3 * eval[e]) << e;
        EXPECT_GT(std::abs(l1[e] - l2[e]), 1e-3 * eval[e]) << e;
      }
    }
  }
}

// Why kExpectation is the default: the same trained weights evaluated with
// Keras' identity rule are far worse on a regression problem.
TEST(MlpTrainerTest, ExpectationEvalBeatsKerasIdentityEval) {
  const Synthetic train(4096, 5), val(1024, 6);
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 64, 64, 64, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(t.ok());
  const std::vector<float> expectation = TrainSynthetic(&*t, train, val, 40);
  TrainerOptions keras = TrainerOptions::Adam();
  keras.alpha_dropout_eval = AlphaDropoutEval::kIdentity;
  Result<MlpTrainer> k = MlpTrainer::Create(Shape(3, {4, 64, 64, 64, 2}), keras);
  ASSERT_TRUE(k->SetTrainingParameters(t->training_parameters()).ok());
  std::vector<float> identity;
  ASSERT_TRUE(k->Evaluate(val.X(), val.Y(), &identity).ok());
  for (int e = 0; e < 3; ++e) {
    EXPECT_GT(identity[e], 10 * expectation[e]) << "encoder " << e;
    RecordProperty("mse_expectation_" + std::to_string(e), std::to_string(expectation[e]));
    RecordProperty("mse_identity_" + std::to_string(e), std::to_string(identity[e]));
  }
}

// A bank exported from one trainer warm-starts another: SetParameters takes
// the evaluated form, so the second trainer evaluates the same function.
TEST(MlpTrainerTest, SetParametersTakesTheEvaluatedForm) {
  const Synthetic train(512, 11), val(200, 12);
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 16, 16, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(t.ok());
  const std::vector<float> mse = TrainSynthetic(&*t, train, val, 3);
  Result<MlpTrainer> u = MlpTrainer::Create(Shape(3, {4, 16, 16, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(u->SetParameters(t->parameters()).ok());
  std::vector<float> again;
  ASSERT_TRUE(u->Evaluate(val.X(), val.Y(), &again).ok());
  for (int e = 0; e < 3; ++e) EXPECT_NEAR(again[e], mse[e], 1e-5 * mse[e]);
  // Warm start one encoder from another bank's encoder.
  ASSERT_TRUE(u->SetEncoderParameters(0, t->parameters(), 2).ok());
  ASSERT_TRUE(u->Evaluate(val.X(), val.Y(), &again).ok());
  std::vector<float> pred_t(6 * val.n), pred_u(6 * val.n);
  ASSERT_TRUE(t->Predict(val.X(), {pred_t.data(), 6, val.n}).ok());
  ASSERT_TRUE(u->Predict(val.X(), {pred_u.data(), 6, val.n}).ok());
  for (int j = 0; j < val.n; ++j) {
    for (int o = 0; o < 2; ++o) {
      EXPECT_NEAR(pred_u[6 * j + o], pred_t[6 * j + 4 + o], 1e-5 * (1 + std::abs(pred_t[6 * j + 4 + o])));
    }
  }
}

// ------------------------------------------------------------- determinism

MlpBankParameters TrainFew(int threads, Optimizer opt, std::vector<float>* last_loss) {
  TrainerOptions o = opt == Optimizer::kAdam ? TrainerOptions::Adam() : TrainerOptions::Paper();
  o.num_threads = threads;
  o.seed = 77;
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(5, {10, 16, 16, 3}), o);
  EXPECT_TRUE(t.ok());
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<float> x(10 * 24), y(15 * 24);
  for (int step = 0; step < 15; ++step) {
    for (float& v : x) v = n(rng);
    for (float& v : y) v = n(rng);
    EXPECT_TRUE(t->TrainBatch({x.data(), 10, 24}, {y.data(), 15, 24}, last_loss).ok());
  }
  return t->training_parameters();
}

TEST(MlpTrainerTest, SameSeedSameResultForAnyThreadCount) {
  for (Optimizer opt : {Optimizer::kRmsprop, Optimizer::kAdam}) {
    std::vector<float> l1, l2, l3;
    const MlpBankParameters p1 = TrainFew(1, opt, &l1);
    const MlpBankParameters p2 = TrainFew(2, opt, &l2);
    const MlpBankParameters p3 = TrainFew(3, opt, &l3);
    EXPECT_TRUE(BitwiseEqual(p1, p2));
    EXPECT_TRUE(BitwiseEqual(p1, p3));
    EXPECT_EQ(0, std::memcmp(l1.data(), l2.data(), l1.size() * 4));
    EXPECT_EQ(0, std::memcmp(l1.data(), l3.data(), l1.size() * 4));
  }
  // A different seed gives different weights.
  TrainerOptions a, b;
  b.seed = a.seed + 1;
  EXPECT_FALSE(BitwiseEqual(MlpTrainer::Create(Shape(2, {4, 3, 1}), a)->training_parameters(),
                            MlpTrainer::Create(Shape(2, {4, 3, 1}), b)->training_parameters()));
}

TEST(MlpTrainerTest, SaveRestoreThenContinueEqualsUninterrupted) {
  for (Optimizer opt : {Optimizer::kRmsprop, Optimizer::kAdam}) {
    TrainerOptions o = opt == Optimizer::kAdam ? TrainerOptions::Adam() : TrainerOptions::Paper();
    const MlpBankShape shape = Shape(4, {8, 12, 12, 2});
    std::mt19937 rng(11);
    std::normal_distribution<float> n(0.0f, 1.0f);
    std::vector<std::vector<float>> xs(20, std::vector<float>(8 * 16)), ys(20, std::vector<float>(8 * 16));
    for (auto& v : xs) for (float& f : v) f = n(rng);
    for (auto& v : ys) for (float& f : v) f = n(rng);
    auto step = [&](MlpTrainer* t, int i) {
      ASSERT_TRUE(t->TrainBatch({xs[i].data(), 8, 16}, {ys[i].data(), 8, 16}, nullptr).ok());
    };
    Result<MlpTrainer> a = MlpTrainer::Create(shape, o);
    ASSERT_TRUE(a.ok());
    for (int i = 0; i < 10; ++i) step(&*a, i);
    ASSERT_TRUE(a->SnapshotBest(1).ok());
    ASSERT_TRUE(a->SetActive(2, false).ok());
    const std::string path = TempPath("state.mnt");
    ASSERT_TRUE(a->SaveState(path).ok());
    for (int i = 10; i < 20; ++i) step(&*a, i);

    TrainerOptions o2 = o;
    o2.seed = 999;  // the restored random streams must win over the seed
    o2.num_threads = 1;
    Result<MlpTrainer> b = MlpTrainer::Create(shape, o2);
    ASSERT_TRUE(b.ok());
    Status s = b->LoadState(path);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_FALSE(b->active(2));
    EXPECT_TRUE(b->has_best(1));
    EXPECT_FALSE(b->has_best(0));
    EXPECT_EQ(b->step(0), 10);
    EXPECT_EQ(b->step(2), 10);
    for (int i = 10; i < 20; ++i) step(&*b, i);
    EXPECT_TRUE(BitwiseEqual(a->training_parameters(), b->training_parameters()));
    EXPECT_EQ(b->step(0), 20);
    EXPECT_EQ(b->step(2), 10);
    // The best snapshot survived too.
    ASSERT_TRUE(a->RestoreBest(1).ok());
    ASSERT_TRUE(b->RestoreBest(1).ok());
    EXPECT_TRUE(BitwiseEqual(a->training_parameters(), b->training_parameters()));
  }
}

TEST(MlpTrainerTest, LoadStateRefusesMismatchesAndCorruption) {
  Result<MlpTrainer> a = MlpTrainer::Create(Shape(2, {5, 4, 2}), TrainerOptions::Paper());
  ASSERT_TRUE(a.ok());
  const std::string path = TempPath("state_bad.mnt");
  ASSERT_TRUE(a->SaveState(path).ok());
  Result<MlpTrainer> other_shape = MlpTrainer::Create(Shape(2, {5, 6, 2}), TrainerOptions::Paper());
  Status s = other_shape->LoadState(path);
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  Result<MlpTrainer> adam = MlpTrainer::Create(Shape(2, {5, 4, 2}), TrainerOptions::Adam());
  const MlpBankParameters before = adam->training_parameters();
  s = adam->LoadState(path);
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  EXPECT_TRUE(BitwiseEqual(before, adam->training_parameters()));  // unchanged on failure
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  bytes[bytes.size() - 5] ^= 0x40;
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  Result<MlpTrainer> c = MlpTrainer::Create(Shape(2, {5, 4, 2}), TrainerOptions::Paper());
  EXPECT_EQ(c->LoadState(path).code(), Status::Code::kCorrupt);
  EXPECT_EQ(c->LoadState(TempPath("nope.mnt")).code(), Status::Code::kNotFound);
}

// ------------------------------------------------- optimizer step semantics

struct OneStep {
  MlpBankParameters before, after;
  std::vector<float> gw0;  // gradient of layer-0 weights of encoder 0
};

OneStep TakeOneStep(const TrainerOptions& o) {
  const MlpBankShape shape = Shape(1, {3, 4, 2});
  Result<MlpTrainer> t = MlpTrainer::Create(shape, o);
  std::vector<float> x = {0.5f, -1.0f, 2.0f, 1.0f, 0.25f, -0.5f};
  std::vector<float> y = {1.0f, -1.0f, 0.5f, 2.0f};
  OneStep r;
  r.before = t->training_parameters();
  EncoderNet<float> net(shape.widths);
  EncoderNet<float>::Params p;
  std::vector<float> gw0(12), gb0(4), gw1(8), gb1(2);
  p.w = {r.before.weights[0].data(), r.before.weights[1].data()};
  p.b = {r.before.biases[0].data(), r.before.biases[1].data()};
  EncoderNet<float>::Grads g;
  g.w = {gw0.data(), gw1.data()};
  g.b = {gb0.data(), gb1.data()};
  net.LossAndGradients(p, x.data(), 2, y.data(), 2, nullptr, nullptr, 0, &g);
  r.gw0 = gw0;
  EXPECT_TRUE(t->TrainBatch({x.data(), 3, 2}, {y.data(), 2, 2}, nullptr).ok());
  r.after = t->training_parameters();
  return r;
}

TEST(MlpTrainerTest, RmspropStepFollowsKerasFormula) {
  for (bool inside : {false, true}) {
    TrainerOptions o = TrainerOptions::Paper();
    o.dropout_rate = 0;
    o.learning_rate = 0.01f;
    o.rmsprop_epsilon = 1e-2f;  // large, so the two epsilon placements differ clearly
    o.rmsprop_epsilon_inside_sqrt = inside;
    const OneStep s = TakeOneStep(o);
    for (size_t i = 0; i < s.gw0.size(); ++i) {
      const double g = s.gw0[i];
      const double ms = (1 - 0.9) * g * g;
      const double denom = inside ? std::sqrt(ms + 1e-2) : std::sqrt(ms) + 1e-2;
      const double expected = s.before.weights[0][i] - 0.01 * g / denom;
      EXPECT_NEAR(s.after.weights[0][i], expected, 1e-6) << i << " inside=" << inside;
    }
  }
}

TEST(MlpTrainerTest, AdamStepFollowsKerasFormula) {
  TrainerOptions o = TrainerOptions::Adam(0.01f);
  o.dropout_rate = 0;
  const OneStep s = TakeOneStep(o);
  const double lr_t = 0.01 * std::sqrt(1 - 0.999) / (1 - 0.9);
  for (size_t i = 0; i < s.gw0.size(); ++i) {
    const double g = s.gw0[i];
    const double m = 0.1 * g, v = 0.001 * g * g;
    const double expected = s.before.weights[0][i] - lr_t * m / (std::sqrt(v) + 1e-7);
    EXPECT_NEAR(s.after.weights[0][i], expected, 1e-6) << i;
  }
}

// ------------------------------------------------------ per-encoder control

TEST(MlpTrainerTest, FrozenEncodersAreUntouchedAndReportNaN) {
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 5, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->SetActive(1, false).ok());
  const MlpBankParameters before = t->training_parameters();
  const Synthetic d(16, 1);
  std::vector<float> loss;
  ASSERT_TRUE(t->TrainBatch(d.X(), d.Y(), &loss).ok());
  ASSERT_EQ(loss.size(), 3u);
  EXPECT_TRUE(std::isnan(loss[1]));
  EXPECT_FALSE(std::isnan(loss[0]));
  const MlpBankParameters after = t->training_parameters();
  const size_t n0 = 5 * 4;
  for (size_t i = 0; i < n0; ++i) EXPECT_EQ(after.weights[0][n0 + i], before.weights[0][n0 + i]);
  EXPECT_NE(after.weights[0][0], before.weights[0][0]);
  EXPECT_EQ(t->step(1), 0);
  EXPECT_EQ(t->step(0), 1);
  EXPECT_EQ(t->SetActive(3, false).code(), Status::Code::kInvalidArgument);
}

TEST(MlpTrainerTest, BestSnapshotAndWarmStart) {
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 6, 6, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(t.ok());
  const Synthetic d(64, 2);
  EXPECT_EQ(t->RestoreBest(0).code(), Status::Code::kInvalidArgument);
  ASSERT_TRUE(t->SnapshotBest(0).ok());
  const MlpBankParameters snap = t->training_parameters();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(t->TrainBatch(d.X(), d.Y(), nullptr).ok());
  const MlpBankParameters trained = t->training_parameters();
  ASSERT_TRUE(t->RestoreBest(0).ok());
  const MlpBankParameters restored = t->training_parameters();
  for (int l = 0; l < 3; ++l) {
    const size_t nw = restored.weights[l].size() / 3;
    for (size_t i = 0; i < nw; ++i) {
      EXPECT_EQ(restored.weights[l][i], snap.weights[l][i]);                    // encoder 0 restored
      EXPECT_EQ(restored.weights[l][nw + i], trained.weights[l][nw + i]);      // encoder 1 kept
    }
  }
  // Warm start encoder 2 from encoder 1.
  ASSERT_TRUE(t->CopyEncoder(1, 2).ok());
  EXPECT_EQ(t->step(2), 0);
  EXPECT_EQ(t->step(1), 5);
  const MlpBankParameters copied = t->training_parameters();
  for (int l = 0; l < 3; ++l) {
    const size_t nw = copied.weights[l].size() / 3, nb = copied.biases[l].size() / 3;
    for (size_t i = 0; i < nw; ++i) EXPECT_EQ(copied.weights[l][2 * nw + i], copied.weights[l][nw + i]);
    for (size_t i = 0; i < nb; ++i) EXPECT_EQ(copied.biases[l][2 * nb + i], copied.biases[l][nb + i]);
  }
  ASSERT_TRUE(t->CopyEncoder(1, 0, /*copy_optimizer_state=*/true).ok());
  EXPECT_EQ(t->step(0), 5);
  EXPECT_FALSE(t->has_best(0));
  // Warm start from another bank's encoder.
  MlpBankParameters other = MlpBankParameters::Zeros(Shape(1, {4, 6, 6, 2}));
  other.biases[2][1] = 3.5f;
  ASSERT_TRUE(t->SetEncoderParameters(1, other, 0).ok());
  EXPECT_EQ(t->training_parameters().biases[2][3], 3.5f);
  EXPECT_EQ(t->SetEncoderParameters(1, MlpBankParameters::Zeros(Shape(1, {4, 7, 6, 2})), 0).code(),
            Status::Code::kInvalidArgument);
}

TEST(MlpTrainerTest, WeightedLossMasksTargets) {
  Result<MlpTrainer> t = MlpTrainer::Create(Shape(3, {4, 8, 2}), TrainerOptions::Adam());
  ASSERT_TRUE(t.ok());
  const Synthetic d(50, 3);
  std::vector<float> w(d.y.size(), 1.0f);
  for (size_t i = 0; i < w.size(); i += 2) w[i] = 0.0f;  // mask every first output
  std::vector<float> mse_w, mse;
  ASSERT_TRUE(t->Evaluate(d.X(), d.Y(), {w.data(), 6, d.n}, &mse_w).ok());
  std::vector<float> pred(d.y.size());
  ASSERT_TRUE(t->Predict(d.X(), {pred.data(), 6, d.n}).ok());
  for (int e = 0; e < 3; ++e) {
    double sse = 0;
    for (int j = 0; j < d.n; ++j) {
      const double err = pred[6 * j + 2 * e + 1] - d.y[6 * j + 2 * e + 1];
      sse += err * err;
    }
    EXPECT_NEAR(mse_w[e], sse / d.n, 1e-5 * sse / d.n);
  }
  // An all-zero weight batch is loss 0 and no step.
  std::vector<float> zero(d.y.size(), 0.0f), loss;
  const MlpBankParameters before = t->training_parameters();
  ASSERT_TRUE(t->TrainBatch(d.X(), d.Y(), {zero.data(), 6, d.n}, &loss).ok());
  EXPECT_EQ(loss[0], 0.0f);
  EXPECT_EQ(t->step(0), 0);
  EXPECT_TRUE(BitwiseEqual(before, t->training_parameters()));
  // Bad dims are refused.
  EXPECT_EQ(t->TrainBatch(d.X(), d.Y(), {zero.data(), 5, d.n}, &loss).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(t->TrainBatch(d.X(0, 3), d.Y(0, 4), &loss).code(), Status::Code::kInvalidArgument);
}


}  // namespace
}  // namespace mocapnet::offline