"""The one exception type that user-facing code turns into a one-line error."""


class AGCError(Exception):
    """Bad input or a missing asset: the message names what is wrong and how to fix it."""
