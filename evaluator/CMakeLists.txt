# attractor-evaluator arrives with the Distributed runtime issue.
