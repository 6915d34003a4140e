"""A misspelt keyword argument of a public function or class names the one meant: Python
before 3.13 says only that it is unexpected, and the CLI and TOML already say "did you mean"."""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar, cast

from ._format import did_you_mean

__all__ = ["suggest_keywords"]

_P = ParamSpec("_P")
_R = TypeVar("_R")
_T = TypeVar("_T")

_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def _wrap(fn: Callable[_P, _R], shown: str) -> Callable[_P, _R]:
    names = [p.name for p in inspect.signature(fn).parameters.values() if p.kind in _NAMED]

    @functools.wraps(fn)
    def call(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return fn(*args, **kwargs)
        except TypeError as exc:
            # Only the call's own binding failure: the body never ran with an unknown name.
            bad = next((k for k in kwargs if k not in names), None)
            if bad is None or "unexpected keyword argument" not in str(exc):
                raise
            hint = did_you_mean(bad.lower(), names)  # "B" for "b" too
            raise TypeError(f"{shown}() got an unexpected keyword argument {bad!r}{hint}") from None

    return call


def suggest_keywords(obj: _T) -> _T:
    """``obj`` (a function, or a class whose ``__init__`` is wrapped) with a "did you mean"
    for a misspelt keyword argument; nothing else changes, and a correct call costs a ``try``."""
    if isinstance(obj, type):
        init = cast(Any, obj).__init__
        obj.__init__ = _wrap(init, obj.__name__)  # type: ignore[misc]
        return obj
    fn = cast(Callable[..., Any], obj)
    return cast(_T, _wrap(fn, fn.__qualname__))
