#include "mocapnet/status.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace mocapnet {
namespace {

Result<int> Parsed(const std::string& text) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) {
    return Status::InvalidArgument("'" + text + "' is not a count");
  }
  return std::stoi(text);
}

// The sum of the counts, or the first refusal.
Result<int> Sum(const std::vector<std::string>& texts) {
  int sum = 0;
  for (const std::string& text : texts) {
    MOCAPNET_ASSIGN_OR_RETURN(const int n, Parsed(text));
    sum += n;
  }
  return sum;
}

Status Store(const std::string& text, std::vector<int>* out) {
  out->emplace_back();
  MOCAPNET_ASSIGN_OR_RETURN(out->back(), Parsed(text));
  return Status::Ok();
}

Status BothCounts(const std::string& a, const std::string& b) {
  MOCAPNET_RETURN_IF_ERROR(Parsed(a).status());
  MOCAPNET_RETURN_IF_ERROR(Parsed(b).status());
  return Status::Ok();
}

TEST(Status, AssignOrReturnGivesTheValueOrReturnsTheFirstError) {
  const Result<int> sum = Sum({"1", "20", "300"});
  ASSERT_TRUE(sum.ok());
  EXPECT_EQ(*sum, 321);
  const Result<int> refused = Sum({"1", "x2", "y3"});
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(refused.status().message(), "'x2' is not a count");
}

TEST(Status, AssignOrReturnAssignsToAnExistingPlace) {
  std::vector<int> stored;
  EXPECT_TRUE(Store("7", &stored).ok());
  EXPECT_FALSE(Store("seven", &stored).ok());
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0], 7);
  EXPECT_EQ(stored[1], 0);  // left as it was
}

TEST(Status, ReturnIfErrorReturnsTheFirstError) {
  EXPECT_TRUE(BothCounts("1", "2").ok());
  EXPECT_EQ(BothCounts("1", "b").message(), "'b' is not a count");
  EXPECT_EQ(BothCounts("a", "b").message(), "'a' is not a count");
}

}  // namespace
}  // namespace mocapnet
