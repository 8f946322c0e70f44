"""Before and after data collection: the declared analysis plan, the preregistration lock,
power by simulation and simulated participants (bots)."""
