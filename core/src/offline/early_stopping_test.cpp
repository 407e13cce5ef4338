#include "mocapnet/offline/early_stopping.h"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace mocapnet::offline {
namespace {

TEST(EarlyStoppingTest, KerasSemanticsPerEncoder) {
  EarlyStopping es(3);  // min_delta 0.001, patience 5
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // e0 improves by less than min_delta each epoch; e1 by 0.01; e2 is NaN.
  const std::vector<std::vector<float>> epochs = {
      {1.0f, 1.0f, nan},     {0.9995f, 0.99f, nan}, {0.9992f, 0.98f, nan},
      {0.9991f, 0.97f, nan}, {0.9994f, 0.96f, nan}, {0.9993f, 0.95f, nan},
      {0.5f, 0.94f, nan}};
  std::vector<std::vector<bool>> improved, stopped;
  for (const auto& l : epochs) {
    ASSERT_TRUE(es.Update(l).ok());
    improved.push_back({es.improved(0), es.improved(1), es.improved(2)});
    stopped.push_back({es.stopped(0), es.stopped(1), es.stopped(2)});
  }
  // e0: strictly better at epochs 0-3 (snapshot), never better by 0.001,
  // so it stops after 5 epochs of waiting (at epoch 5) and ignores epoch 6.
  EXPECT_EQ(improved[3][0], true);
  EXPECT_EQ(improved[4][0], false);
  EXPECT_EQ(stopped[4][0], false);
  EXPECT_EQ(stopped[5][0], true);
  EXPECT_EQ(improved[6][0], false);
  EXPECT_EQ(es.best_epoch(0), 3);
  EXPECT_FLOAT_EQ(static_cast<float>(es.best_loss(0)), 0.9991f);
  // e1 keeps improving.
  for (const auto& i : improved) EXPECT_TRUE(i[1]);
  EXPECT_FALSE(es.stopped(1));
  EXPECT_EQ(es.wait(1), 0);
  // e2 (NaN) never improves and stops after `patience` epochs.
  EXPECT_FALSE(stopped[3][2]);
  EXPECT_TRUE(stopped[4][2]);
  EXPECT_EQ(es.best_epoch(2), -1);
  EXPECT_FALSE(es.all_stopped());
  EXPECT_EQ(es.Update(std::vector<float>(2)).code(), Status::Code::kInvalidArgument);

  // Round trip through a tensor file.
  TensorFileWriter w;
  ASSERT_TRUE(es.AppendTo(&w, "run/").ok());
  Result<TensorFile> f = TensorFile::Parse(w.Serialize(), "es");
  ASSERT_TRUE(f.ok());
  Result<EarlyStopping> back = EarlyStopping::FromTensorFile(*f, "run/");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->epochs(), es.epochs());
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(back->stopped(e), es.stopped(e));
    EXPECT_EQ(back->wait(e), es.wait(e));
    EXPECT_EQ(back->best_epoch(e), es.best_epoch(e));
  }
}

TEST(EarlyStoppingTest, RelativeMode) {
  EarlyStopping::Options o;
  o.min_delta = 0.01;  // 1%
  o.patience = 2;
  o.relative = true;
  EarlyStopping es(1, o);
  for (float l : {0.001f, 0.000995f, 0.000992f}) ASSERT_TRUE(es.Update(std::vector<float>{l}).ok());
  // Both later losses are less than 1% below 0.001: two epochs of waiting.
  EXPECT_TRUE(es.stopped(0));
  EXPECT_TRUE(es.improved(0));  // but 0.000992 is still the best so far
  EarlyStopping es2(1, o);
  for (float l : {0.001f, 0.00098f, 0.00096f}) ASSERT_TRUE(es2.Update(std::vector<float>{l}).ok());
  EXPECT_FALSE(es2.stopped(0));
}

}  // namespace
}  // namespace mocapnet::offline
