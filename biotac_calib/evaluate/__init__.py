"""Error statistics of the held-out scoring (mean, median, RMSE, p95), and the probed sensor."""
