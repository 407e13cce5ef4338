#include "mocapnet/offline/encoder_net.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "mocapnet/mlp_bank.h"

namespace mocapnet::offline {
namespace {

using internal::EncoderNet;

// ------------------------------------------------- gradient check (double)

// One encoder's parameters in double, with pointer views for EncoderNet.
struct DoubleNet {
  std::vector<int> widths;
  std::vector<std::vector<double>> w, b, gw, gb;

  DoubleNet(std::vector<int> wd, uint32_t seed) : widths(std::move(wd)) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    for (size_t l = 0; l + 1 < widths.size(); ++l) {
      const double s = std::sqrt(1.0 / widths[l]);
      w.emplace_back(static_cast<size_t>(widths[l]) * widths[l + 1]);
      b.emplace_back(widths[l + 1]);
      for (double& v : w.back()) v = s * n(rng);
      for (double& v : b.back()) v = 0.2 * n(rng);
      gw.emplace_back(w.back().size());
      gb.emplace_back(b.back().size());
    }
  }
  EncoderNet<double>::Params P() const {
    EncoderNet<double>::Params p;
    for (size_t l = 0; l < w.size(); ++l) {
      p.w.push_back(w[l].data());
      p.b.push_back(b[l].data());
    }
    return p;
  }
  EncoderNet<double>::Grads G() {
    EncoderNet<double>::Grads g;
    for (size_t l = 0; l < w.size(); ++l) {
      g.w.push_back(gw[l].data());
      g.b.push_back(gb[l].data());
    }
    return g;
  }
};

struct GradCase {
  std::vector<int> widths;
  bool dropout = false;
  bool weights = false;
  double eval_scale = 1.0;  // evaluation-mode dropout scale (no masks)
};

void CheckGradients(const GradCase& c) {
  const int B = 7;
  DoubleNet net(c.widths, 42);
  const int d_in = c.widths.front(), d_out = c.widths.back();
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> x(static_cast<size_t>(d_in) * B), t(static_cast<size_t>(d_out) * B),
      sw(t.size());
  for (double& v : x) v = n(rng);
  for (double& v : t) v = n(rng);
  for (size_t i = 0; i < sw.size(); ++i) sw[i] = (i % 5 == 0) ? 0.0 : 0.5 + std::abs(n(rng));
  std::vector<std::vector<uint8_t>> keep;
  std::vector<const uint8_t*> keep_ptrs;
  for (size_t l = 1; l + 1 < c.widths.size(); ++l) {
    keep.emplace_back(static_cast<size_t>(c.widths[l]) * B);
    for (uint8_t& k : keep.back()) k = (rng() % 5 == 0) ? 0 : 1;  // ~20% dropped
  }
  for (auto& k : keep) keep_ptrs.push_back(k.data());
  const uint8_t* const* kp = c.dropout ? keep_ptrs.data() : nullptr;
  const double* swp = c.weights ? sw.data() : nullptr;

  EncoderNet<double> en(c.widths);
  en.set_eval_scale(c.eval_scale);
  EncoderNet<double>::Grads g = net.G();
  en.LossAndGradients(net.P(), x.data(), B, t.data(), d_out, swp, kp, 0.2, &g);
  auto loss = [&] {
    return en.LossAndGradients(net.P(), x.data(), B, t.data(), d_out, swp, kp, 0.2, nullptr);
  };
  const double h = 1e-6;
  int checked = 0;
  auto check = [&](std::vector<double>& params, const std::vector<double>& grads,
                   const std::string& what) {
    for (size_t i = 0; i < params.size(); ++i) {
      const double saved = params[i];
      params[i] = saved + h;
      const double lp = loss();
      params[i] = saved - h;
      const double lm = loss();
      params[i] = saved;
      const double numeric = (lp - lm) / (2 * h);
      ASSERT_NEAR(grads[i], numeric, 1e-6 * std::max(1.0, std::abs(numeric)))
          << what << " [" << i << "]";
      ++checked;
    }
  };
  for (size_t l = 0; l < net.w.size(); ++l) {
    check(net.w[l], net.gw[l], "layer " + std::to_string(l) + " weight");
    check(net.b[l], net.gb[l], "layer " + std::to_string(l) + " bias");
  }
  EXPECT_GT(checked, 0);
}

TEST(GradientCheckTest, SeluHiddenAndLinearOutput) { CheckGradients({{5, 8, 6, 3}}); }
TEST(GradientCheckTest, FourStageEncoder) { CheckGradients({{4, 7, 6, 5, 2}}); }
TEST(GradientCheckTest, LinearOnly) { CheckGradients({{6, 3}}); }
TEST(GradientCheckTest, AlphaDropoutWithFixedMask) { CheckGradients({{5, 8, 6, 3}, true}); }
TEST(GradientCheckTest, WeightedMaskedLoss) { CheckGradients({{5, 8, 6, 3}, true, true}); }
TEST(GradientCheckTest, EvalModeDropoutScale) { CheckGradients({{5, 8, 6, 3}, false, false, 0.7}); }

TEST(GradientCheckTest, FloatPathMatchesDouble) {
  const std::vector<int> widths = {6, 9, 7, 2};
  const int B = 11;
  DoubleNet dn(widths, 3);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> x(6 * B), t(2 * B);
  for (double& v : x) v = n(rng);
  for (double& v : t) v = n(rng);
  EncoderNet<double> ed(widths);
  EncoderNet<double>::Grads gd = dn.G();
  const double ld = ed.LossAndGradients(dn.P(), x.data(), B, t.data(), 2, nullptr, nullptr, 0, &gd);

  std::vector<std::vector<float>> w, b, gw, gb;
  EncoderNet<float>::Params pf;
  EncoderNet<float>::Grads gf;
  for (size_t l = 0; l < dn.w.size(); ++l) {
    w.emplace_back(dn.w[l].begin(), dn.w[l].end());
    b.emplace_back(dn.b[l].begin(), dn.b[l].end());
    gw.emplace_back(w.back().size());
    gb.emplace_back(b.back().size());
  }
  for (size_t l = 0; l < w.size(); ++l) {
    pf.w.push_back(w[l].data());
    pf.b.push_back(b[l].data());
    gf.w.push_back(gw[l].data());
    gf.b.push_back(gb[l].data());
  }
  const std::vector<float> xf(x.begin(), x.end()), tf(t.begin(), t.end());
  EncoderNet<float> ef(widths);
  const double lf = ef.LossAndGradients(pf, xf.data(), B, tf.data(), 2, nullptr, nullptr, 0, &gf);
  EXPECT_NEAR(lf, ld, 1e-5 * ld);
  for (size_t l = 0; l < w.size(); ++l) {
    for (size_t i = 0; i < gw[l].size(); ++i) EXPECT_NEAR(gw[l][i], dn.gw[l][i], 1e-5) << l << " " << i;
    for (size_t i = 0; i < gb[l].size(); ++i) EXPECT_NEAR(gb[l][i], dn.gb[l][i], 1e-5) << l << " " << i;
  }
}

TEST(AlphaDropoutTest, KeepsZeroMeanUnitVariance) {
  for (double rate : {0.05, 0.2, 0.5}) {
    const internal::AlphaDropout d = internal::AlphaDropout::ForRate(rate);
    EXPECT_NEAR(d.alpha_p, -kSeluLambda * kSeluAlpha, 1e-6);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double sum = 0, sum2 = 0;
    const int count = 1000000;
    for (int i = 0; i < count; ++i) {
      const double x = n(rng);
      const double y = u(rng) >= rate ? d.a * x + d.b : d.a * d.alpha_p + d.b;
      sum += y;
      sum2 += y * y;
    }
    const double mean = sum / count, var = sum2 / count - mean * mean;
    EXPECT_NEAR(mean, 0.0, 5e-3) << rate;
    EXPECT_NEAR(var, 1.0, 1e-2) << rate;
  }
  // Keras AlphaDropout(0.2) constants.
  const internal::AlphaDropout k = internal::AlphaDropout::ForRate(0.2);
  EXPECT_NEAR(k.a, 0.8789, 1e-4);
  EXPECT_NEAR(k.b, 0.3090, 1e-4);
}

}  // namespace
}  // namespace mocapnet::offline
