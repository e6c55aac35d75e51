"""Library errors name library parameters, never command-line options (issue 22 item 3);
the front ends name the option that sets each parameter (``cli_terms``)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from comfort_planner.cli.common import LIBRARY_TERMS, cli_terms
from comfort_planner.io import sizing

ROOT = Path(__file__).resolve().parents[1]
FLAG = re.compile(r"(?<![\w-])--[a-z]")


def _messages(path: Path):
    """String pieces of every ``raise`` and ``warnings.warn`` in a module, with lines."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        is_warn = (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "warn"
        )
        if isinstance(node, ast.Raise) or is_warn:
            for part in ast.walk(node):
                if isinstance(part, ast.Constant) and isinstance(part.value, str):
                    yield part.lineno, part.value


def _library_modules():
    for top in ("comfort_planner", "smc", "waypoints"):
        for p in sorted((ROOT / top).rglob("*.py")):
            if "cli" not in p.relative_to(ROOT).parts:
                yield p


def test_no_library_message_names_a_command_line_option():
    found = [
        f"{p.relative_to(ROOT)}:{line}: {text!r}"
        for p in _library_modules()
        for line, text in _messages(p)
        if FLAG.search(text)
    ]
    assert found == []


def test_the_scan_would_see_a_flag(tmp_path):
    bad = tmp_path / "m.py"
    bad.write_text('def f(x):\n    raise ValueError(f"use --ds {x} or more")\n')
    assert [t for _, t in _messages(bad) if FLAG.search(t)] == ["use --ds ", " or more"][:1]


def test_cli_terms_name_the_options():
    assert cli_terms("use ds=5 or more") == "use --ds 5 or more"
    assert cli_terms("try a finer grid (CasadiTiming(ds=...))") == "try a finer grid (--ds)"
    assert cli_terms("use dt=0.1 or more") == "use --dt 0.1 or more"
    assert cli_terms("raise it to v_max=0.2 m/s") == "raise it to --v-max 0.2 m/s"
    assert cli_terms("(drop degrees=True)") == "(drop --degrees)"
    assert cli_terms("needs a gyro (with_navigation(..., gyro=YawGyro()))") == (
        "needs a gyro (--gyro)"
    )
    assert cli_terms("need marker navigation (NavigationMode.MARKERS)") == (
        "need marker navigation (--navigation markers)"
    )
    # only the parameter itself: a longer name that ends the same way is left alone
    assert cli_terms("a_ds=1, x.dt=2, lower_v_max=3") == "a_ds=1, x.dt=2, lower_v_max=3"
    assert all(cli_terms(lib) != lib for lib, _ in LIBRARY_TERMS)


@pytest.mark.parametrize(
    "call, library, option",
    [
        (lambda: sizing.check_grid(10_000.0, 0.25), "use ds=0.5 or more", "use --ds 0.5 or more"),
        (lambda: sizing.check_samples(1e5, 0.05), "use dt=0.1 or more", "use --dt 0.1 or more"),
        (lambda: sizing.check_trip(200.0, 0.001, 0.01), "v_max=0.02", "--v-max 0.02"),
    ],
)
def test_sizing_says_the_parameter_and_the_cli_says_the_option(call, library, option):
    with pytest.raises(sizing.SizeError) as info:
        call()
    assert library in str(info.value) and "--" not in str(info.value)
    assert option in cli_terms(str(info.value))
