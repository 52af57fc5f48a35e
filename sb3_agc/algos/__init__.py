"""SB3 algorithm classes."""
