"""Batched guided MCTS (see the guided search issue)."""
