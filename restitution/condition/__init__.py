"""Per condition: statistics, measured vs simulated, the model fit, and their figures."""
