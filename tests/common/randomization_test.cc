#include "common/randomization.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "common/episode.h"
#include "common/errors.h"
#include "common/systems.h"
#include "fakes/fake_classifiers.h"

namespace attractor {
namespace {

// The message of the InputError text throws ("" if none).
std::string ErrorOf(const std::string& text, const DynamicalSystem& system) {
  try {
    ParseParamRange(text, system);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Randomization, ParsesAbsoluteAndRelativeRanges) {
  const SystemPtr duffing = MakeSystem("duffing");
  double gamma = 0.0;
  for (const Param& p : duffing->Params())
    if (p.name == "gamma") gamma = p.value;
  const ParamRange a = ParseParamRange("gamma=0.8:1.2", *duffing);
  EXPECT_EQ(a, (ParamRange{"gamma", 0.8, 1.2}));
  const ParamRange r = ParseParamRange("gamma=*0.9:1.1", *duffing);
  EXPECT_EQ(r.name, "gamma");
  EXPECT_DOUBLE_EQ(r.lo, 0.9 * gamma);
  EXPECT_DOUBLE_EQ(r.hi, 1.1 * gamma);
  EXPECT_EQ(ParseParamRange("gamma=1:1", *duffing), (ParamRange{"gamma", 1.0, 1.0}));
  EXPECT_EQ(FormatParamRange({"gamma", 0.9, 1.1}), "gamma=0.9:1.1");
  EXPECT_EQ(ParseAbsoluteParamRange(FormatParamRange(r)), r);  // round trip
}

TEST(Randomization, RefusesBadItemsWithOneLine) {
  const SystemPtr duffing = MakeSystem("duffing");
  EXPECT_EQ(ErrorOf("", *duffing), "--randomize: an empty item (expected NAME=LO:HI)");
  EXPECT_NE(ErrorOf("gamma", *duffing).find("expected NAME=LO:HI"), std::string::npos);
  EXPECT_NE(ErrorOf("gamma=1", *duffing).find("expected NAME=LO:HI"), std::string::npos);
  EXPECT_NE(ErrorOf("=1:2", *duffing).find("expected NAME=LO:HI"), std::string::npos);
  EXPECT_EQ(ErrorOf("gama=1:2", *duffing),
            "--randomize 'gama=1:2': unknown parameter 'gama' (did you mean 'gamma'?)");
  EXPECT_EQ(ErrorOf("gamma=1.2:0.8", *duffing), "--randomize 'gamma=1.2:0.8': LO > HI");
  EXPECT_EQ(ErrorOf("gamma=*1.1:0.9", *duffing), "--randomize 'gamma=*1.1:0.9': LO > HI");
  EXPECT_EQ(ErrorOf("gamma=nan:1", *duffing),
            "--randomize 'gamma=nan:1': 'nan' is not a finite number");
  EXPECT_EQ(ErrorOf("gamma=0:inf", *duffing),
            "--randomize 'gamma=0:inf': 'inf' is not a finite number");
  EXPECT_EQ(ErrorOf("gamma=a:1", *duffing), "--randomize 'gamma=a:1': 'a' is not a number");
  EXPECT_THROW(ParseAbsoluteParamRange("gamma=*0.9:1.1"), InputError);
}

TEST(Randomization, DrawIsDeterministicForASeedAndWithinTheRanges) {
  const std::vector<ParamRange> ranges = {
      {"gamma", 0.9, 1.1}, {"delta", 0.09, 0.11}, {"beta", 1.0, 1.0}};
  std::set<double> gammas;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const std::vector<Param> a = DrawParams(ranges, seed), b = DrawParams(ranges, seed);
    ASSERT_EQ(a.size(), 3u);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].name, ranges[i].name);
      EXPECT_EQ(a[i].value, b[i].value);  // bit for bit
      EXPECT_GE(a[i].value, ranges[i].lo);
      EXPECT_LE(a[i].value, ranges[i].hi);
    }
    EXPECT_EQ(a[2].value, 1.0);  // a constant range is its value
    gammas.insert(a[0].value);
  }
  EXPECT_EQ(gammas.size(), 200u);  // every seed its own draw
  // Spread over the range, not bunched: both halves drawn often.
  int low = 0;
  for (double g : gammas) low += g < 1.0;
  EXPECT_GT(low, 60);
  EXPECT_LT(low, 140);
}

class RandomizedSystem : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    system_ = MakeSystem("duffing");
    set_ = new AttractorSet(DiscoverAttractors(system_));
  }
  static void TearDownTestSuite() { delete set_; }
  static SystemPtr system_;
  static AttractorSet* set_;
};
SystemPtr RandomizedSystem::system_;
AttractorSet* RandomizedSystem::set_ = nullptr;

TEST_F(RandomizedSystem, WithParamsChangesOnlyTheDrawnOnes) {
  const SystemPtr s = WithParams(*system_, {{"gamma", 0.95, ""}});
  for (size_t i = 0; i < s->Params().size(); ++i) {
    const Param& p = s->Params()[i];
    EXPECT_EQ(p.value, p.name == "gamma" ? 0.95 : system_->Params()[i].value) << p.name;
  }
  EXPECT_THROW(WithParams(*system_, {{"omega", -1.0, ""}}), InputError);
}

TEST_F(RandomizedSystem, ContinuedAttractorsStayNearAndDistinct) {
  ASSERT_EQ(set_->Names(), "SA, LA");
  // At the nominal parameters the continuation is the attractor itself.
  const AttractorSet same = ContinueAttractors(system_, *set_, LabelerOptions{}.integrator);
  for (size_t a = 0; a < same.attractors.size(); ++a)
    for (size_t k = 0; k < same.attractors[a].points.size(); ++k)
      for (size_t j = 0; j < 2; ++j)
        EXPECT_NEAR(same.attractors[a].points[k][j], set_->attractors[a].points[k][j], 1e-4);
  // 10% less forcing: both persist, LA's orbit moves.
  const AttractorSet weaker = ContinueAttractors(WithParams(*system_, {{"gamma", 0.9, ""}}), *set_,
                                                 LabelerOptions{}.integrator);
  EXPECT_EQ(weaker.Names(), "SA, LA");
  // The labeler of the drawn system labels its own attractors' points.
  GroundTruthLabeler truth(WithParams(*system_, {{"gamma", 0.9, ""}}), weaker);
  for (int a = 0; a < 2; ++a) {
    std::vector<double> obs = weaker.attractors[a].points[0];
    obs.push_back(0.0);
    int label = -2;
    truth.Classify(obs, std::span<int>(&label, 1));
    EXPECT_EQ(label, a);
  }
}

TEST_F(RandomizedSystem, ValidateRefusesRangesTheSystemOrItsAttractorsDoNotSurvive) {
  const LabelerOptions labeler;
  EXPECT_NO_THROW(Validate({{"gamma", 0.9, 1.1}, {"delta", 0.09, 0.11}}, system_, *set_, labeler));
  EXPECT_THROW(Validate({{"gamma", 0.9, 1.1}, {"gamma", 1.0, 1.1}}, system_, *set_, labeler),
               InputError);
  EXPECT_THROW(Validate({{"omega", -1.0, 1.0}}, system_, *set_, labeler), InputError);
  EXPECT_THROW(Validate({{"gama", 0.9, 1.1}}, system_, *set_, labeler), InputError);
  // omega x 0.9 keeps both attractors, x 1.1 and more only the small orbit
  // (README "Robustness"): the upper corner is refused.
  try {
    Validate({{"omega", 1.26, 1.7}}, system_, *set_, labeler);
    ADD_FAILURE() << "omega up to 1.7 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at omega=1.7 attractors SA and LA do not persist"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(RandomizedSystem, EpisodesDrawFromTheirSeedsAndRunOnTheDrawnSystem) {
  EpisodeConfig c;
  c.randomization.ranges = {{"gamma", 0.9, 1.1}};
  // The batch's classifier only names the attractors: it must never be asked.
  auto never = std::make_shared<testing::FunctionClassifier>(
      *set_, [](std::span<const double>) -> int { throw std::logic_error("nominal classifier"); },
      3);
  EnvBatch a(system_, never, c, 4), b(system_, never, c, 4);
  const std::vector<uint64_t> seeds = {11, 12, 13, 14};
  a.Reset(seeds);
  b.Reset(seeds);
  std::set<double> drawn;
  for (int i = 0; i < 4; ++i) {
    ASSERT_EQ(a.drawn_params(i).size(), 1u);
    EXPECT_EQ(a.drawn_params(i)[0].value, DrawParams(c.randomization.ranges, seeds[i])[0].value);
    EXPECT_EQ(a.drawn_params(i)[0].value, b.drawn_params(i)[0].value);
    drawn.insert(a.drawn_params(i)[0].value);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(a.obs(i)[j], b.obs(i)[j]);  // bit for bit
  }
  EXPECT_EQ(drawn.size(), 4u);
  const std::vector<double> push(4, 1.0);
  for (int k = 0; k < 80; ++k) {
    a.Step(push);
    b.Step(push);
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(a.steps(i), b.steps(i));
    EXPECT_EQ(a.episode_return(i), b.episode_return(i));
    for (int j = 0; j < 3; ++j) EXPECT_EQ(a.obs(i)[j], b.obs(i)[j]);
    // A reached target is the drawn system's ground truth's.
    if (a.reached(i)) {
      DrawnSystem d = MakeDrawnSystem(system_, *set_, LabelerOptions{}, a.drawn_params(i));
      std::vector<double> obs(a.obs(i).begin(), a.obs(i).end());
      int label = -2;
      d.truth->Classify(obs, std::span<int>(&label, 1));
      EXPECT_EQ(label, 1);
    }
  }
  // The phase follows the drawn system's forcing: the start phase plus
  // omega t (omega is not drawn here, so the nominal's).
}

TEST_F(RandomizedSystem, WithoutRangesNothingIsDrawn) {
  auto any = std::make_shared<testing::FunctionClassifier>(
      *set_, [](std::span<const double>) { return 0; }, 3);
  EnvBatch a(system_, any, EpisodeConfig{}, 2);
  const std::vector<uint64_t> seeds = {1, 2};
  a.Reset(seeds);
  EXPECT_TRUE(a.drawn_params(0).empty());
}

}  // namespace
}  // namespace attractor
