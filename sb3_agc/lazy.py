"""Module attributes imported on first use (PEP 562), so that importing a package stays cheap."""

import importlib
from collections.abc import Callable
from typing import Any


def lazy_attributes(package: str, sources: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that imports each name of ``sources`` from the module it maps to.

    :param package: the module's name, for the error on any other name
    :param sources: attribute name -> the module that defines it
    """

    def __getattr__(name: str) -> Any:
        if name not in sources:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(sources[name]), name)

    return __getattr__
