"""roll on Dask distributed: many robots' logs observed at once, one log a task (roll_fleet.observe)."""
