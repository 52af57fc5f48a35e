"""Batched guided MCTS: the paper's planner and the learners' data collector."""

from sb3_agc.search.config import PRESETS, SearchConfig, preset
from sb3_agc.search.mcts import GuidedMCTS, SearchResult
from sb3_agc.search.online import OnlinePlanner
from sb3_agc.search.planner import Planner

__all__ = ["PRESETS", "GuidedMCTS", "OnlinePlanner", "Planner", "SearchConfig", "SearchResult", "preset"]
