"""``agc-zoo``: evaluate, train and compare controllers on the Controls Challenge."""
