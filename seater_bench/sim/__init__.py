"""One closed-loop run, a pure function of its RunSpec: the plant, the loop, the trajectory it records
and the metrics computed from it."""
