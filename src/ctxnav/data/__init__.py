"""Data: run directories, campaigns (local or Ray), the dataset API and the correlation analysis."""

from ctxnav.data.dataset import load, run_summaries
from ctxnav.data.errors import DatasetError

__all__ = ["DatasetError", "load", "run_summaries"]
