"""Experiments: the paper's Section IV and more, run against the emulator, judged by evaluators
that read ground truth (which the services never see)."""
