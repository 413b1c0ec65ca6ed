# attractor-learner arrives with the Distributed runtime issue.
