"""The zoo: registry, configs and results."""
