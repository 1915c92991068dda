// RegainedEpisodes: a restarted service takes each re-sent episode once, and none it got live.
#include "uncertainty_service/regained_episodes.h"

#include <gtest/gtest.h>

namespace bdrl::uncertainty {
namespace {

TEST(RegainedEpisodesTest, ReSentEpisodesBelowTheFirstLiveOneAreTakenOnce) {
  RegainedEpisodes r;
  EXPECT_TRUE(r.Accept(3));  // nothing live yet: everything re-sent is taken
  r.OnLive(10);
  r.OnLive(11);
  EXPECT_TRUE(r.Accept(4));
  EXPECT_FALSE(r.Accept(4));   // twice
  EXPECT_FALSE(r.Accept(10));  // came live
  EXPECT_FALSE(r.Accept(12));  // beyond the first live one: comes live (or was lost on the wire)
  EXPECT_TRUE(r.Accept(9));
  EXPECT_FALSE(r.Accept(-1));
  EXPECT_EQ(r.taken(), 3);
}

}  // namespace
}  // namespace bdrl::uncertainty
