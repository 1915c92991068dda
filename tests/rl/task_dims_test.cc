// The task-size table: exact names, network input lengths 13 (Reach) and 28 (object tasks).
#include "rl/task_dims.h"

#include <gtest/gtest.h>

namespace bdrl::rl {
namespace {

TEST(TaskDimsTest, FindsTheFetchTasksByExactName) {
  const TaskDims* reach = FindTaskDims("FetchReach");
  ASSERT_NE(reach, nullptr);
  EXPECT_EQ(reach->state_dim(), 13);
  for (const char* name : {"FetchPush", "FetchPickAndPlace", "FetchSlide"}) {
    const TaskDims* dims = FindTaskDims(name);
    ASSERT_NE(dims, nullptr) << name;
    EXPECT_EQ(dims->name, name);
    EXPECT_EQ(dims->state_dim(), 28) << name;
    EXPECT_EQ(dims->action_dim, 4);
    EXPECT_EQ(dims->max_steps, 50);
  }
  EXPECT_EQ(FindTaskDims("reach"), nullptr);
  EXPECT_EQ(FindTaskDims(""), nullptr);
  EXPECT_EQ(FindTaskDims("PointMass"), nullptr);
  static_assert(FindTaskDims("FetchSlide")->obs_dim == 25);
}

}  // namespace
}  // namespace bdrl::rl
