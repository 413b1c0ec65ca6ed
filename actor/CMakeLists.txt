# attractor-actor arrives with the Distributed runtime issue.
