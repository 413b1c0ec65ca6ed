// attractor-learner: learner/learner_cli.h.
#include "learner/learner_cli.h"

int main(int argc, char** argv) { return attractor::learner::RunLearnerCommandLine(argc, argv); }
