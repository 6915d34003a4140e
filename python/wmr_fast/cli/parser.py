"""The argument parser: no abbreviations, errors as :class:`UsageError`, "did you mean"."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from .._format import did_you_mean

__all__ = ["Parser", "UsageError", "did_you_mean"]


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """No abbreviations (``--sample`` is not ``--samples``), errors as :class:`UsageError`, and a
    "did you mean" for a misspelt flag or choice."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        ns, extras = super().parse_known_args(args, namespace)
        for x in extras:
            if x.startswith("-"):
                flag = x.split("=", 1)[0]
                hint = did_you_mean(flag, self._option_string_actions)
                raise UsageError(f"{self.prog}: unrecognized argument {flag}{hint}")
        return ns, extras

    def error(self, message: str) -> None:  # type: ignore[override]
        import re

        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m and "did you mean" not in message:
            choices = re.findall(r"'([^']*)'", m.group(2)) or m.group(2).split(", ")
            message += did_you_mean(m.group(1), choices)
        # argparse reads a value starting with "-" (a negative range) as the next flag.
        m = re.match(r"argument (--[\w-]+)(?:/\S+)?: expected one argument$", message)
        if m:
            message += f" (a value starting with '-' must follow '=': {m.group(1)}=-...)"
        raise UsageError(message)
