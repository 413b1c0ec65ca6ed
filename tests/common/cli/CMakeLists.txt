# (common/cli tests: see below)
