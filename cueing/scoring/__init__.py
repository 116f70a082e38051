"""Scoring a cueing filter: from logs, as a black box, and by the Objective Motion Cueing Test."""

from cueing.scoring.blackbox import CallableWashout, ExternalWashout, MotionSample
from cueing.scoring.logs import LogScore, score_logs
from cueing.scoring.omct import OMCT_FREQUENCIES, TESTS, OMCTResult, omct_from_logs, plot_omct, run_omct

__all__ = ["OMCT_FREQUENCIES", "TESTS", "CallableWashout", "ExternalWashout", "LogScore", "MotionSample",
           "OMCTResult", "omct_from_logs", "plot_omct", "run_omct", "score_logs"]
