"""The README's Python examples run as written: every ```python block, in order, in one
namespace (later blocks use the names earlier ones made), in a scratch folder."""

from __future__ import annotations

import re
import textwrap
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"^( *)```python\n(.*?)^\1```", (ROOT / "README.md").read_text(), re.S | re.M)


def test_the_readme_has_python_examples() -> None:
    assert len(BLOCKS) >= 5, len(BLOCKS)


def test_the_readme_s_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    with warnings.catch_warnings():
        # The examples' own warnings (a feasibility caution, say) are theirs to show a reader.
        warnings.simplefilter("ignore")
        for i, (_, code) in enumerate(BLOCKS):
            source = textwrap.dedent(code)
            try:
                exec(compile(source, f"README.md python block {i}", "exec"), namespace)
            except Exception as exc:
                raise AssertionError(f"README python block {i} fails:\n{source}") from exc
    assert (tmp_path / "map.png").stat().st_size > 10_000  # plot_map's picture


def _fenced(text: str) -> list[tuple[str, str]]:
    """The README's fenced blocks as ``(language, body)``."""
    blocks, lang, body = [], None, []
    for line in text.splitlines():
        fence = line.strip()
        if fence.startswith("```"):
            if lang is None:
                lang, body = fence[3:], []
            else:
                blocks.append((lang, "\n".join(body)))
                lang = None
        elif lang is not None:
            body.append(line)
    return blocks


def _cli_commands() -> list[str]:
    """Every ``wmr-fast`` command the README shows: the lines of its console blocks that run it
    (joined across ``\\`` continuations) and its inline code spans; placeholders (``...``),
    synopses (``[--json]``) and ``--help`` aside."""
    text = (ROOT / "README.md").read_text()
    found = []
    for lang, body in _fenced(text):
        if lang == "python":
            continue
        for line in body.replace("\\\n", " ").splitlines():
            line = line.strip().removeprefix("$ ")
            if line.startswith("wmr-fast ") or " && wmr-fast " in line:
                found.append("wmr-fast " + line.split("wmr-fast ", 1)[1])
    found += [" ".join(c.split()) for c in re.findall(r"`(wmr-fast [^`]*)`", text)]
    return [c for c in found if not any(s in c for s in ("...", "[--", "--help"))]


def test_the_readme_s_commands_parse() -> None:
    import shlex

    from wmr_fast.cli import UsageError, build_parser

    commands = _cli_commands()
    assert len(commands) >= 10, commands
    for command in commands:
        try:
            build_parser().parse_args(shlex.split(command, comments=True)[1:])
        except (SystemExit, UsageError) as exc:
            raise AssertionError(f"the README's command does not parse: {command}") from exc
