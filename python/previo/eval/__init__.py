"""Evaluation: trajectory metrics through evo (ATE, RPE), timing summaries, reports (docs/pipeline.md, "Run directory"; README.md, "Numbers")."""

from previo.eval.metrics import AteResult, RpeResult, ate, fig7_segment_lengths, load_trajectory, rpe

__all__ = ["AteResult", "RpeResult", "ate", "fig7_segment_lengths", "load_trajectory", "rpe"]
