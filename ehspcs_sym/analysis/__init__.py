"""Analyses of a derived model: energy, fit (and, as they come, linear, sensitivity, capability)."""
