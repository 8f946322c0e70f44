"""Trust on a live panel: limits per address and per token, places per address, tombstones
of withdrawn ids, the quality rules that hold a junk session's code back, simulated
participants."""
