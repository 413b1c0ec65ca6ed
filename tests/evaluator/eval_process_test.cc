#include "evaluator/eval_process.h"

#include <gtest/gtest.h>

#include <deque>

namespace attractor {
namespace {

pb::PolicySnapshot Snap(uint32_t stage, uint32_t episode, uint32_t incarnation = 0,
                        bool final = false) {
  pb::PolicySnapshot s;
  s.set_stage(stage);
  s.set_stage_episode(episode);
  s.set_global_episode(stage * 100 + episode);
  s.set_incarnation(incarnation);
  s.set_version((uint64_t{incarnation} << 40) + 10 * s.global_episode());
  s.set_final(final);
  return s;
}

TEST(NextToEvaluate, OnePendingIsEvaluated) { EXPECT_EQ(NextToEvaluate({Snap(0, 1)}), 0u); }

TEST(NextToEvaluate, BehindTakesTheNewestOfTheStage) {
  EXPECT_EQ(NextToEvaluate({Snap(0, 1), Snap(0, 2), Snap(0, 3)}), 2u);
}

TEST(NextToEvaluate, EveryEpisodeTakesTheOldest) {
  EXPECT_EQ(NextToEvaluate({Snap(0, 1), Snap(0, 2), Snap(0, 3)}, true), 0u);
  // but still skips a dead incarnation
  EXPECT_EQ(NextToEvaluate({Snap(0, 50), Snap(0, 41, 1), Snap(0, 42, 1)}, true), 1u);
}

TEST(NextToEvaluate, EveryEpisodeKeepsAnOlderIncarnationsEpisodesBeforeTheCheckpoint) {
  // Resumed from the episode-40 checkpoint: the old 38..40 are the run's
  // history, its 41 and later and its final are dead.
  const std::deque<pb::PolicySnapshot> p = {Snap(0, 38), Snap(0, 42), Snap(0, 41, 1)};
  EXPECT_EQ(NextToEvaluate(p, true), 0u);
  EXPECT_EQ(NextToEvaluate({Snap(0, 40), Snap(0, 41, 1)}, true), 0u);
  EXPECT_EQ(NextToEvaluate({Snap(0, 42), Snap(0, 41, 1)}, true), 1u);
  EXPECT_EQ(NextToEvaluate({Snap(0, 39, 0, true), Snap(0, 40, 1)}, true), 1u);
}

TEST(NextToEvaluate, AnOlderIncarnationsLastPolicyOfAStageIsNotSkipped) {
  // Stage 0 ended at episode 100 before the checkpoint (stage 1, episode 5):
  // the old incarnation's episode 100 is the stage's result.
  const std::deque<pb::PolicySnapshot> p = {Snap(0, 99), Snap(0, 100), Snap(1, 1), Snap(1, 6, 1)};
  EXPECT_EQ(NextToEvaluate(p), 1u);
}

TEST(NextToEvaluate, NeverSkipsTheLastPolicyOfAStage) {
  const std::deque<pb::PolicySnapshot> p = {Snap(0, 98), Snap(0, 99), Snap(0, 100), Snap(1, 1),
                                            Snap(1, 2)};
  EXPECT_EQ(NextToEvaluate(p), 2u);  // stage 0's episode 100, then stage 1
}

TEST(NextToEvaluate, StopsAtTheFinalSnapshot) {
  EXPECT_EQ(NextToEvaluate({Snap(0, 5), Snap(0, 6, 0, true)}), 1u);
  EXPECT_EQ(NextToEvaluate({Snap(0, 6, 0, true), Snap(0, 7)}), 0u);
}

TEST(NextToEvaluate, SnapshotsOfADeadIncarnationAreSkipped) {
  // The learner was restarted at episode 40: the old incarnation's episodes
  // 50..52 are dead; the newest of the new incarnation's stage comes next.
  const std::deque<pb::PolicySnapshot> p = {Snap(0, 50), Snap(0, 51), Snap(0, 52), Snap(0, 41, 1),
                                            Snap(0, 42, 1)};
  EXPECT_EQ(NextToEvaluate(p), 4u);
}

}  // namespace
}  // namespace attractor
