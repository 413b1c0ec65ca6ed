// Expects FromProto(msg, net) to throw InputError mentioning `what` and to
// leave the network as it was (the network-parameter tests of common/policy
// and learner/).
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "attractor.pb.h"
#include "common/errors.h"

namespace attractor::testing {

template <typename Net>
void ExpectRefused(const pb::NetworkParams& msg, Net* net, const std::string& what) {
  const auto before = net->params();
  try {
    FromProto(msg, net);
    ADD_FAILURE() << "accepted; expected a refusal about " << what;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
  EXPECT_EQ(net->params(), before);
}

}  // namespace attractor::testing
