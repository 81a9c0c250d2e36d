"""``hvs-sweep``: many runs of one experiment over starts, targets, obstacles and faults."""
