// The ranks without a launcher, and how a global batch is cut into the ranks' parts.
#include <gtest/gtest.h>

#include <cstdlib>

#include "dist/ranks.hpp"
#include "train/data_parallel.hpp"

using casg::train::rank_part;

TEST(Ranks, OneRankWithoutALauncher) {
  const casg::dist::Ranks& r = casg::dist::Ranks::world();
  EXPECT_TRUE(r.single());
  EXPECT_TRUE(r.root());
  EXPECT_EQ(r.size(), 1);
  EXPECT_EQ(r.local_size(), 1);
  EXPECT_EQ(casg::dist::launcher_size(), 0);
}

TEST(Ranks, TheLauncherSaysHowMany) {
  ASSERT_EQ(setenv("OMPI_COMM_WORLD_SIZE", "3", 1), 0);
  EXPECT_EQ(casg::dist::launcher_size(), 3);
  unsetenv("OMPI_COMM_WORLD_SIZE");
  ASSERT_EQ(setenv("PMI_SIZE", "2", 1), 0);
  EXPECT_EQ(casg::dist::launcher_size(), 2);
  unsetenv("PMI_SIZE");
  EXPECT_EQ(casg::dist::launcher_size(), 0);
}

TEST(Ranks, TimeoutMustBePositive) {
  casg::dist::Ranks& r = casg::dist::Ranks::world();
  EXPECT_THROW(r.set_timeout(0), std::exception);
  EXPECT_THROW(r.set_timeout(-1), std::exception);
  r.set_timeout(12.5);
  EXPECT_EQ(r.timeout(), 12.5);
  r.set_timeout(300);
}

TEST(DataParallel, PartsCoverTheBatchInRankOrder) {
  for (size_t n : {0, 1, 7, 16, 17, 64})
    for (int ranks : {1, 2, 3, 5}) {
      size_t next = 0;
      for (int r = 0; r < ranks; ++r) {
        const auto [b, e] = rank_part(n, r, ranks);
        EXPECT_EQ(b, next) << n << " items, rank " << r << " of " << ranks;
        EXPECT_LE(e - b, n / size_t(ranks) + 1);
        EXPECT_GE(e - b, n / size_t(ranks));
        next = e;
      }
      EXPECT_EQ(next, n) << n << " items over " << ranks << " ranks";
    }
  EXPECT_EQ(rank_part(16, 1, 2), std::make_pair(size_t(8), size_t(16)));
}

TEST(DataParallel, OneRankTakesTheWholeBatch) {
  const casg::train::DataParallel dp;
  EXPECT_TRUE(dp.single());
  EXPECT_EQ(dp.global_batch(8), 8);
  const std::vector<int> all{4, 5, 6};
  EXPECT_EQ(dp.part_of(all), all);
}
