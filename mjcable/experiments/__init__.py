"""Experiments built on the runner: one run's verdict and artefacts, batches on local or Ray
engines, the generated benchmark, the oracle, reports and plots."""
