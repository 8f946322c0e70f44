"""Taking part: starting and resuming a session, identity, assignment to between cells,
answers and ratings, completion, withdrawal, start limits, recruiting, heartbeat and the
next trial of adaptive procedures."""
