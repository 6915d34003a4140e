"""Hypothesis fuzzing of the command line: random flags and random (malformed, unknown-key,
wrong-typed) TOML configs. Every run ends with exit 0, or exit 2 and one line on stderr — never a
traceback."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmr_fast import cli

EXAMPLES = int(os.environ.get("WMR_FUZZ_EXAMPLES", "60"))
# Flags that keep any run that does start small; the fuzzed part comes after and may override.
SMALL = [
    "--samples",
    "2",
    "--k11",
    "1:2:2",
    "--k23",
    "1:2:2",
    "--duration",
    "0.5",
    "--threads",
    "1",
]
KEYS = sorted(cli.sweep.SWEEP_KEYS) + ["sampels", "k-11", "", "out_dir", "axes"]
SCALARS = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
)
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=4))
TOKENS = st.one_of(
    st.sampled_from(
        ["--k11", "--k23", "--samples", "--seed", "--base-gains", "--init-spread", "--v-max",
         "--a-max", "--wheel-base", "--law", "--reference", "--ts", "--direction", "--log",
         "--no-limits", "--pose-noise", "--slip", "--lag", "--tile-cells", "--bogus", "-x",
         "--delay", "--wheel-base-scale", "--wheel-scale", "--axis", "--effort-weight"]
    ),
    st.sampled_from(["0", "-1", "1e400", "nan", "inf", "2:1:3", "1:2:0", "1:2:2", "a,b,c",
                     "0.1,0,0", "1,2,3,4,5,6", "linear", "pid", "circle", "x", "0:2", "1.05:0.95",
                     "1.02,0.98", "1.5", "k22=1:2:2", "k23=1:2:2:lin", "k32=1:2:2",
                     "zeta=0.5:0.9:2", "k22=2:1:3", "k22=nan:1:2", "k22", "=1:2:2", "-0.5"]),
    st.text(max_size=8),
)  # fmt: skip


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)


def _check(rc: int, err: str) -> None:
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        assert err.startswith("wmr-fast: error:") and err.count("\n") == 1, err


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(st.dictionaries(st.sampled_from(KEYS), VALUES, max_size=4), st.booleans())
def test_fuzz_toml_configs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], cfg: dict[str, object], garble: bool
) -> None:
    text = "".join(f"{k or 'x'} = {_toml_value(v)}\n" for k, v in cfg.items())
    if garble:
        text = text[: len(text) // 2] + "= [\n"
    path = tmp_path / "c.toml"
    path.write_text(text)
    rc = cli.main(["sweep", "--config", str(path), "--out", str(tmp_path / "o"), *SMALL])
    _check(rc, capsys.readouterr().err)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(st.lists(TOKENS, max_size=6), st.sampled_from(["sweep", "simulate", "analyze", "nope"]))
def test_fuzz_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], command: str
) -> None:
    extra = SMALL if command == "sweep" else []
    out = ["--out", str(tmp_path / "o")] if command in ("sweep", "simulate") else []
    try:
        rc = cli.main([command, *out, *extra, *argv])
    except SystemExit as exc:  # --help and --version exit 0 through argparse
        rc = int(exc.code or 0)
    _check(rc, capsys.readouterr().err)


AXIS = st.one_of(
    st.builds(
        lambda name, rng: f"{name}={rng}",
        st.sampled_from(["k11", "k12", "k13", "k21", "k22", "k23", "zeta", "b", "q1", "k32", ""]),
        st.sampled_from(["1:2:2", "0:1:2:lin", "0:1:2", "2:1:2", "1:2:0", "nan:1:2", "1:inf:2",
                         "1:2:2:cubic", "1:2", "x"]),
    ),
    st.text(max_size=10),
)  # fmt: skip


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    st.lists(AXIS, max_size=3),
    st.one_of(st.none(), st.sampled_from(["0", "0.5", "-1", "nan", "inf", "x", "1e400"])),
)
def test_fuzz_axis_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], axes: list[str], weight: str | None
) -> None:
    argv = ["sweep", "--out", str(tmp_path / "o"), "--samples", "2", "--duration", "0.5",
            "--threads", "1"]  # fmt: skip
    for a in axes:
        argv += ["--axis", a]
    if weight is not None:
        argv += ["--effort-weight", weight]
    _check(cli.main(argv), capsys.readouterr().err)
