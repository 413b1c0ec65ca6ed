// attractor-learner's command line as a function: trains attractor-selection
// policies (CEM or DDPG) over the curriculum of action bounds. --in-process:
// rollouts, learner and evaluation in this process; otherwise (--run-id) the
// distributed learner: attractor-actor processes roll out over DDS
// (learner/dds_trainer.h) and evaluation runs here.
//
// The executable's main and the Python module's train() (deploy/python) call
// it, so both parse, check and report alike: the table on std::cout, progress
// and errors on std::cerr (one line "attractor-learner: message").
#pragma once

namespace attractor::learner {

// argv[0] is the program name. Returns the exit status (common/cli/run_main.h:
// 0 done, 1 failure, 2 bad input, 130 interrupted).
int RunLearnerCommandLine(int argc, const char* const* argv);

}  // namespace attractor::learner
