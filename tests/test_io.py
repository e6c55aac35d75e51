"""Inputs that cannot exhaust or block, outputs that cannot hurt (comfort_planner.io).

Every CLI case checks the exit code, that stderr is one line, and that nothing was
written or changed. Devices are never created in the real /dev: a FIFO (``os.mkfifo``)
stands in for them, and one test makes a real character device inside a private mount
namespace (``unshare -m`` with a tmpfs), skipped where that is not allowed.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from comfort_planner import Limits
from comfort_planner import errors as _errors
from comfort_planner.cli.common import UsageError, run_main, write_outputs
from comfort_planner.cli.plan import main as plan_main
from comfort_planner.errors import ObstacleFileError
from comfort_planner.io import inputs as cio
from comfort_planner.io import outputs as _outputs
from comfort_planner.io import sizing
from comfort_planner.verification.obstacles import load_obstacles
from waypoints import HeadingWarning, WaypointError, bundled, load_route, parse_route

AL = str(bundled("AL.csv"))
SHORT = "name,x,y,theta\nA,0,0,0\nB,5,0,0\n"


def _plan(argv, capsys):
    code = plan_main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and not p.is_fifo()}


@pytest.fixture
def route(tmp_path) -> Path:
    p = tmp_path / "short.csv"
    p.write_text(SHORT)
    return p


def _in_time(fn, seconds=10.0):
    """Run ``fn`` in a thread; fail (instead of hanging) if it does not return in time."""
    box = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001
            box["error"] = exc

    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(seconds)
    assert not th.is_alive(), "blocked"
    if "error" in box:
        raise box["error"]
    return box.get("value")


# --------------------------------------------------------------------------- inputs


def test_fifo_inputs_are_refused_without_blocking(tmp_path, route):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(WaypointError, match="it is a FIFO, not a regular file"):
        _in_time(lambda: load_route(fifo))
    with pytest.raises(ObstacleFileError, match="it is a FIFO"):
        _in_time(lambda: load_obstacles(fifo))
    with pytest.raises(cio.InputError, match="FIFO"):
        _in_time(lambda: cio.read_input_text(fifo, what="trajectory"))


def test_fifo_as_waypoints_or_obstacles_exits_2(tmp_path, route, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for argv in ([fifo], [route, "--obstacles", fifo]):
        code, _, err = _in_time(lambda argv=argv: _plan(argv, capsys))
        assert code == 2 and "FIFO" in _one_line(err)


def test_oversized_and_non_utf8_files_are_refused(tmp_path):
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:  # sparse: no 9 MiB actually written
        f.truncate(sizing.MAX_INPUT_BYTES + 1)
    t0 = time.monotonic()
    with pytest.raises(WaypointError, match=f"more than the maximum {sizing.MAX_INPUT_BYTES}"):
        load_route(big)
    assert time.monotonic() - t0 < 5.0
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"name,x,y,theta\nA,0,0,\xff\n")
    with pytest.raises(WaypointError, match="not UTF-8 text: invalid byte 0xff"):
        load_route(bad)
    with pytest.raises(cio.InputError, match="more than the maximum 10"):
        cio.read_input_text(bad, max_bytes=10)
    with pytest.raises(WaypointError, match="is a folder|Is a directory"):
        load_route(tmp_path)


@pytest.mark.parametrize(
    ("text", "value"),
    [("1.5", 1.5), ("-2e-3", -0.002), ("+.5", 0.5), ("7.", 7.0), (" 3 ", 3.0), ("1E2", 100.0)],
)
def test_number_grammar_accepts_plain_decimals(text, value):
    assert cio.parse_number(text) == value


@pytest.mark.parametrize(
    "text",
    ["1_5", "1_000", "١", "٣.٥", "１", "0x10", "nan", "-inf", "Infinity", "1e400", "", "1,5", "½"],
)
def test_number_grammar_refuses_the_rest(text):
    with pytest.raises(ValueError) as err:
        cio.parse_number(text)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("bad", ["1_0", "١", "1e999", "nan"])
def test_one_grammar_for_files_and_options(tmp_path, capsys, bad):
    f = tmp_path / "r.csv"
    f.write_text(f"name,x,y,theta\nA,0,0,0\nB,{bad},0,0\n")
    code, _, err = _plan([f], capsys)
    assert code == 2 and "column 'x'" in _one_line(err)
    g = tmp_path / "ok.csv"
    g.write_text(SHORT)
    code, _, err = _plan([g, "--v-max", bad], capsys)
    assert code == 2 and "--v-max" in _one_line(err)


def test_an_input_exactly_at_the_size_cap_is_read_one_byte_over_is_refused(tmp_path):
    f = tmp_path / "ten.csv"
    f.write_bytes(b"0123456789")
    assert cio.read_input_text(f, max_bytes=10) == "0123456789"  # exactly the cap: whole
    f.write_bytes(b"0123456789A")
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text(f, max_bytes=10)
    assert str(err.value) == f"{f}: cannot read file: 11 bytes, more than the maximum 10"
    big = tmp_path / "big.csv"
    with open(big, "wb") as g:  # sparse: exactly the default cap, 8 reads of 1 MiB
        g.truncate(sizing.MAX_INPUT_BYTES)
    text = cio.read_input_text(big)
    assert len(text) == sizing.MAX_INPUT_BYTES and text.count("\0") == len(text)


def test_a_file_of_several_reads_comes_back_byte_for_byte(tmp_path):
    body = "".join(f"W{i},{i}.5,-{i},0.25\n" for i in range(120_000))  # ~2.4 MB: 3 reads
    assert len(body) > 2 << 20
    f = tmp_path / "long.csv"
    f.write_bytes(b"\xef\xbb\xbf" + body.encode())
    assert cio.read_input_text(f) == body  # chunks joined as they are, the BOM removed


def test_a_file_longer_than_its_size_says_is_cut_at_the_cap():
    proc = Path("/proc/self/status")  # a regular file whose st_size is 0
    if not proc.is_file() or proc.stat().st_size != 0:
        pytest.skip("no /proc/self/status of size 0 here")
    assert cio.read_input_text(proc).startswith("Name:")
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text(proc, max_bytes=10, what="status")
    assert str(err.value) == f"{proc}: cannot read status: more than the maximum 10 bytes"


def test_short_reads_are_joined_and_counted_against_the_cap(tmp_path, monkeypatch):
    """A read may return fewer bytes than asked (POSIX; network and FUSE file systems do):
    the pieces are joined in order and their total, not the last one, meets the cap."""
    real_read = os.read
    monkeypatch.setattr(os, "read", lambda fd, n: real_read(fd, min(n, 3)))
    f = tmp_path / "ten.csv"
    f.write_bytes(b"0123456789")
    assert cio.read_input_text(f, max_bytes=10) == "0123456789"
    proc = Path("/proc/self/status")
    if proc.is_file() and proc.stat().st_size == 0:
        with pytest.raises(cio.InputError) as err:
            cio.read_input_text(proc, max_bytes=100)
        assert str(err.value) == f"{proc}: cannot read file: more than the maximum 100 bytes"


def test_os_errors_are_one_line_with_the_reason(tmp_path, monkeypatch):
    missing = tmp_path / "missing.csv"
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text(missing, what="waypoint file")
    assert str(err.value) == f"{missing}: cannot read waypoint file: No such file or directory"
    f = tmp_path / "r.csv"
    f.write_text(SHORT)
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text(f / "x")
    assert str(err.value) == f"{f / 'x'}: cannot read file: Not a directory"
    # An error while reading: /proc/self/mem at offset 0 (never mapped) is EIO.
    mem = "/proc/self/mem"
    try:
        fd = os.open(mem, os.O_RDONLY)
    except OSError:
        fd = None
    if fd is not None:
        try:
            os.read(fd, 1)
            eio = False
        except OSError as exc:
            eio = exc.errno == errno.EIO
        finally:
            os.close(fd)
        if eio:
            with pytest.raises(cio.InputError) as err:
                cio.read_input_text(mem, what="memory")
            assert str(err.value) == f"{mem}: cannot read memory: Input/output error"

    # A file system that answers EAGAIN to a read (FUSE may): refused, never retried.
    def would_block(fd, n):
        raise BlockingIOError(errno.EAGAIN, os.strerror(errno.EAGAIN))

    monkeypatch.setattr(os, "read", would_block)
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text(f)
    assert str(err.value) == f"{f}: cannot read file: reading would block"


@pytest.mark.parametrize("flag", ["O_NONBLOCK", "O_NOCTTY", "O_CLOEXEC"])
def test_a_platform_without_an_open_flag_still_reads(tmp_path, monkeypatch, flag):
    """Where ``os`` lacks O_NONBLOCK, O_NOCTTY or O_CLOEXEC (Windows), the flag is left
    out: the file is still opened for reading only."""
    f = tmp_path / "r.csv"
    f.write_text(SHORT)
    f.chmod(0o444)
    monkeypatch.delattr(os, flag)
    assert cio.read_input_text(f) == SHORT


@pytest.mark.skipif(not hasattr(os, "fork") or not hasattr(os, "setsid"), reason="POSIX only")
def test_a_terminal_is_refused_and_never_becomes_the_controlling_terminal(tmp_path):
    """Opening a terminal without O_NOCTTY makes it the controlling terminal of a session
    leader that has none: the refused input would have taken over the process's terminal.
    (The session leader is a forked child; the same call on a regular file in this process
    lets mutmut see that this test calls read_input_text.)"""
    import pty

    f = tmp_path / "r.csv"
    f.write_text(SHORT)
    assert cio.read_input_text(f) == SHORT
    try:
        master, slave = pty.openpty()
    except OSError:
        pytest.skip("no pseudo-terminals here")
    name = os.ttyname(slave)
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 3
        try:
            os.setsid()  # a new session, without a controlling terminal
            try:
                cio.read_input_text(name, what="trajectory")
                code = 4
            except cio.InputError as exc:
                code = 0 if "it is a character device, not a regular file" in str(exc) else 5
            if code == 0:
                try:
                    os.close(os.open("/dev/tty", os.O_RDONLY | os.O_NOCTTY))
                    code = 1  # the terminal became the session's
                except OSError:
                    pass
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    os.close(slave)
    os.close(master)
    assert os.waitstatus_to_exitcode(status) == 0


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e3", 1000.0), (" 2 ", 2.0), ("+1", 1.0), ("\t-0.5\n", -0.5), ("1e-400", 0.0)],
)
def test_number_grammar_edge_cases_accepted(text, value):
    assert cio.parse_number(text) == value


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1e400", "'1e400' overflows to inf"),
        (" -1E999 ", "'-1E999' overflows to -inf"),
        ("nan", "non-finite value 'nan' (NaN/inf not allowed)"),
        (" NaN ", "non-finite value 'NaN' (NaN/inf not allowed)"),
        ("-inf", "non-finite value '-inf' (NaN/inf not allowed)"),
        ("+Infinity", "non-finite value '+Infinity' (NaN/inf not allowed)"),
        ("inf-", "not a number: 'inf-' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
        ("1_000", "not a number: '1_000' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
        ("0x10", "not a number: '0x10' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
        ("١", "not a number: '١' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
        ("", "not a number: '' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
        ("x" * 41, f"not a number: '{'x' * 37}...' (plain ASCII decimal, e.g. 1.5 or 2e-3)"),
    ],
)
def test_number_grammar_messages(text, message):
    with pytest.raises(ValueError) as err:
        cio.parse_number(text)
    assert str(err.value) == message


@pytest.mark.parametrize(
    ("value", "message"),
    [(None, "not a number: None"), (1.5, "not a number: 1.5"), (b"1", "not a number: b'1'")],
)
def test_a_number_that_is_not_text_is_refused_by_name(value, message):
    with pytest.raises(ValueError) as err:
        cio.parse_number(value)
    assert str(err.value) == message


def test_brackets_in_geojson_names_or_wkt_comments_do_not_hide_the_nesting(tmp_path):
    """A name of closing brackets, or a comment line of them, used to take levels off the
    count and let a deeper map through to the parsers (``RecursionError`` in JSON, a
    segmentation fault in GEOS's WKT reader at 100,000 levels)."""
    deep = 40
    geojson = tmp_path / "map.geojson"
    geojson.write_text(
        '{"type": "FeatureCollection", "name": "' + "]" * deep + '", "features": '
        + "[" * deep + "]" * deep + "}"
    )  # fmt: skip
    wkt = tmp_path / "map.wkt"
    wkt.write_text(
        "  # " + ")" * deep + "\n" + "GEOMETRYCOLLECTION (" * deep + "POINT (1 2)" + ")" * deep
    )
    for path in (geojson, wkt):
        with pytest.raises(ObstacleFileError) as err:
            load_obstacles(path)
        assert str(err.value) == (
            f"{path}: nested more than 32 levels deep; flatten the geometry collections"
        )
    # Brackets inside a name no longer count at all: a map named "[[[…" is fine.
    square = "[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]"
    named = tmp_path / "named.geojson"
    named.write_text(
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": '
        '{"name": "' + "[" * deep + '"}, "geometry": {"type": "Polygon", "coordinates": ['
        + square + "]}}]}"
    )  # fmt: skip
    assert load_obstacles(named).labels == ("feature 1 (" + "[" * deep + ")",)


def test_coordinates_coarser_than_the_resolution_are_refused():
    lim = sizing.MAX_ABS_COORDINATE_M
    assert float(__import__("numpy").spacing(lim)) <= sizing.COORDINATE_RESOLUTION_M * 2
    parse_route(f"name,x,y,theta\nA,{lim - 10},0,0\nB,{lim - 5},0,0\n")
    for text in (
        "name,x,y,theta\nA,1e12,0,0\nB,1000000000005,0,0\n",  # a 5 m route offset by 1e12 m
        "name,x,y,theta\nA,0,0,0\nB,0,-1e308,0\n",
    ):
        with pytest.raises(WaypointError, match="too large.*local origin"):
            parse_route(text)


def test_marker_coordinates_are_bounded_too():
    from waypoints import parse_markers

    assert len(parse_markers("name,x,y\nM1,1,2\n")) == 1
    with pytest.raises(WaypointError, match="too large"):
        parse_markers("name,x,y\nM1,1e13,2\n")


def test_too_many_waypoints_is_refused_quickly():
    text = "name,x,y,theta\n" + "".join(f"W{i},{i},0,0\n" for i in range(10_000))
    t0 = time.monotonic()
    with pytest.raises(WaypointError, match="more than the maximum 1000 waypoints"):
        parse_route(text)
    assert time.monotonic() - t0 < 2.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("aw_max", 1e300),
        ("v_max", 1e-5),
        ("a_max", 0.0),
        ("jerk_max", float("nan")),
        ("k_factor", 1e308),
    ],
)
def test_limits_out_of_range_are_refused(field, value):
    with pytest.raises(ValueError, match=f"{field} must be between"):
        Limits(**{field: value})


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--aw-max", "1e300"], "aw_max must be between"),
        (["--v-max", "1e-5"], "v_max must be between"),
        (["--v-max=-1e308"], "v_max must be between"),
        (["--jerk-max", "1e308"], "jerk_max must be between"),
    ],
)
def test_extreme_options_exit_2_in_one_line(route, capsys, argv, needle):
    code, _, err = _plan([route, *argv], capsys)
    assert code == 2 and needle in _one_line(err)


def test_long_routes_and_slow_trips_are_sized_before_planning(tmp_path, capsys):
    far = tmp_path / "far.csv"
    far.write_text("name,x,y,theta\nA,0,0,0\nB,100000,0,0\n")  # 100 km
    t0 = time.monotonic()
    code, _, err = _plan([far], capsys)
    line = _one_line(err)
    assert code == 2 and "4e+05 intervals" in line and "--ds 5" in line
    assert time.monotonic() - t0 < 20.0
    slow = tmp_path / "slow.csv"
    slow.write_text("name,x,y,theta\nA,0,0,0\nB,200,0,0\n")
    code, _, err = _plan([slow, "--v-max", "0.001", "--ds", "1"], capsys)
    line = _one_line(err)
    assert code == 2 and "samples" in line and "--v-max" in line


def test_sizing_messages_name_the_figure_and_the_fix():
    # the library names its own parameters, never a command-line option
    with pytest.raises(sizing.SizeError, match=r"use ds=0\.5 or more") as grid:
        sizing.check_grid(10_000.0, 0.25)
    assert "--" not in str(grid.value)
    assert sizing.check_grid(10.0, 0.25) == 40
    with pytest.raises(sizing.SizeError, match=r"use dt=0\.1 or more") as samples:
        sizing.check_samples(1e5, 0.05)
    assert "--" not in str(samples.value)
    with pytest.raises(sizing.SizeError, match=r"raise it to v_max=2 m/s") as trip:
        sizing.check_trip(20_000.0, 0.001, 0.01)
    assert "--" not in str(trip.value)
    # No dt can help (it goes up to 1 s): the advice says what can.
    with pytest.raises(sizing.SizeError, match="shorten the route or its dwells"):
        sizing.check_samples(1e9, 0.01)
    with pytest.raises(sizing.SizeError, match="obstacle vertices"):
        sizing.check_vertices(sizing.MAX_OBSTACLE_VERTICES + 1, "map.wkt")


def test_nested_and_far_obstacles_exit_2(tmp_path, route, capsys):
    cases = {
        "deep.json": "[" * 100_000 + "]" * 100_000,
        "deep.wkt": "GEOMETRYCOLLECTION(" * 5000 + "POINT(0 0)" + ")" * 5000,
        "far.wkt": "POLYGON((1e300 0, 2e300 1, 1e300 2, 1e300 0))\n",
    }
    for name, text in cases.items():
        f = tmp_path / name
        f.write_text(text)
        t0 = time.monotonic()
        code, _, err = _plan([route, "--obstacles", f], capsys)
        line = _one_line(err)
        assert code == 2, line
        assert ("nested more than" in line) if "deep" in name else ("too large" in line)
        assert time.monotonic() - t0 < 20.0


def test_headings_against_the_travel_direction_warn():
    with pytest.warns(HeadingWarning, match=r"<string>:4: waypoint 'C': heading 0° is 90°"):
        parse_route("name,x,y,theta\nA,0,0,0\nB,5,0,0\nC,5,5,0\n")  # an L, every theta 0
    with pytest.warns(HeadingWarning, match="waypoint 'B'"):
        parse_route("name,x,y,theta\nA,0,0,0\nB,5,0,3.1\nC,10,0,0\n")  # B backwards
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", HeadingWarning)
        load_route(AL)  # the bundled route has none


def test_a_heading_warning_is_one_line_on_the_command_line(tmp_path, capsys):
    f = tmp_path / "L.csv"
    f.write_text("name,x,y,theta\nA,0,0,0\nB,5,0,0\nC,5,5,0\n")
    code, _, err = _plan([f], capsys)
    assert code in (0, 5)
    line = _one_line(err) if code == 0 else err.strip().splitlines()[0]
    assert line.startswith("plan: warning: ") and "waypoint 'C'" in line


# --------------------------------------------------------------------------- outputs


def test_output_naming_an_input_is_refused_before_any_work(route, capsys):
    before = route.read_bytes()
    code, out, err = _plan([route, "-o", route], capsys)
    assert code == 2 and "is the input file" in _one_line(err)
    assert out == "" and route.read_bytes() == before
    # Through a symbolic link, too.
    link = route.with_name("alias.csv")
    link.symlink_to(route.name)
    code, _, err = _plan([route, "--report", link], capsys)
    assert code == 2 and "is the input file" in _one_line(err)
    assert route.read_bytes() == before


def test_two_outputs_on_one_path_are_refused(tmp_path, route, capsys):
    target = tmp_path / "a.out"
    code, out, err = _plan([route, "-o", target, "--report", target], capsys)
    assert code == 2 and "the same file as -o" in _one_line(err)
    assert out == "" and not target.exists()


def test_fifo_output_is_refused_and_kept(tmp_path, route, capsys):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    code, _, err = _in_time(lambda: _plan([route, "-o", fifo], capsys))
    assert code == 2 and "it is a FIFO; outputs only replace regular files" in _one_line(err)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


_UNSHARE = shutil.which("unshare")


@pytest.mark.skipif(_UNSHARE is None or os.geteuid() != 0, reason="needs unshare -m as root")
def test_device_output_is_refused_in_a_private_mount_namespace(tmp_path, route):
    """A real character device (1, 3: null) on a tmpfs that only the child process sees."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    script = (
        f"mount -t tmpfs none {mnt} && mknod {mnt}/null c 1 3 && "
        f"{sys.executable} -m comfort_planner.cli.plan {route} -o {mnt}/null; rc=$?; "
        f"test -c {mnt}/null && echo still-a-device; ls -a {mnt}; exit $rc"
    )
    try:
        res = subprocess.run(
            [_UNSHARE, "-m", "--propagation", "private", "sh", "-c", script],
            capture_output=True,
            text=True,
            timeout=120,
        )
    except subprocess.TimeoutExpired:  # pragma: no cover
        pytest.fail("plan blocked on a device")
    if "mount:" in res.stderr or "unshare:" in res.stderr:
        pytest.skip(f"no private mount namespace here: {res.stderr.strip()[:80]}")
    assert res.returncode == 2, res.stderr
    assert "it is a character device" in res.stderr
    assert "still-a-device" in res.stdout
    assert ".tmp" not in res.stdout
    assert not any(mnt.iterdir())  # the tmpfs lived only in the namespace


def test_symlink_output_is_written_through(tmp_path, route, capsys):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    code, _, err = _plan([route, "--report", link], capsys)
    assert code == 0, err
    assert link.is_symlink() and os.readlink(link) == target.name
    assert target.read_text().startswith("{")
    # A dangling link creates its target.
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to("made.csv")
    assert _plan([route, "-o", dangling], capsys)[0] == 0
    assert dangling.is_symlink() and (tmp_path / "made.csv").read_text().startswith(
        "# comfort-planner-trajectory: 1\n"
    )


def test_existing_files_keep_their_permissions(tmp_path, route, capsys):
    out = tmp_path / "private.csv"
    out.write_text("old")
    out.chmod(0o600)
    assert _plan([route, "-o", out], capsys)[0] == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o600
    assert out.read_text().startswith("# comfort-planner-trajectory: 1\n")
    new = tmp_path / "new.csv"
    umask = os.umask(0o022)
    try:
        assert _plan([route, "-o", new], capsys)[0] == 0
    finally:
        os.umask(umask)
    assert stat.S_IMODE(new.stat().st_mode) == 0o644


def test_read_only_targets_are_refused(tmp_path, route, capsys):
    out = tmp_path / "ro.csv"
    out.write_text("keep")
    out.chmod(0o444)
    code, _, err = _plan([route, "-o", out], capsys)
    assert code == 2 and "read-only" in _one_line(err)
    assert out.read_text() == "keep" and stat.S_IMODE(out.stat().st_mode) == 0o444


def test_a_254_character_name_works(tmp_path, route, capsys):
    out = tmp_path / ("x" * 250 + ".csv")
    assert len(out.name) == 254
    code, _, err = _plan([route, "-o", out], capsys)
    assert code == 0, err
    assert out.read_text().startswith("# comfort-planner-trajectory: 1\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([route.name, out.name])


def test_commit_is_all_or_nothing_when_a_rename_fails(tmp_path, monkeypatch):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    real_replace = os.replace
    calls = []

    def flaky(src, dst):
        calls.append((str(src), str(dst)))
        if str(dst) == str(b):
            raise PermissionError(13, "simulated failure", str(dst))
        return real_replace(src, dst)

    outs = _outputs.AtomicOutputs()
    outs.add(a, lambda f: f.write_text("new a"))
    outs.add(b, lambda f: f.write_text("new b"))
    monkeypatch.setattr(cio.os, "replace", flaky)
    with pytest.raises(PermissionError):
        outs.commit()
    monkeypatch.undo()
    assert a.read_text() == "old a" and b.read_text() == "old b"  # a was restored
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]  # no tmp, no bak


def test_a_failing_writer_leaves_nothing(tmp_path):
    a = tmp_path / "a.txt"

    def boom(f):
        f.write_text("half")
        raise RuntimeError("writer failed")

    with pytest.raises(RuntimeError):
        write_outputs("plan", [(str(a), lambda f: f.write_text("ok")), (str(tmp_path / "b"), boom)])
    assert list(tmp_path.iterdir()) == []


def test_sigterm_cleans_up_like_sigint(tmp_path):
    def writer(f):
        f.write_text("partial")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the signal interrupts this
        f.write_text("never")

    with pytest.raises(KeyboardInterrupt):
        write_outputs(
            "plan",
            [
                (str(tmp_path / "a.txt"), lambda f: f.write_text("a")),
                (str(tmp_path / "b.txt"), writer),
            ],
        )
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # handler restored

    def run(args):
        write_outputs("plan", [(str(tmp_path / "c.txt"), writer)])
        return 0

    class _P:
        def parse_args(self, argv):
            return None

    assert run_main("plan", _P, run, []) == 130
    assert list(tmp_path.iterdir()) == []


def _wait_for_cpu(proc: subprocess.Popen, cpu_s: float, wall_s: float = 60.0) -> None:
    """Return once ``proc`` has used ``cpu_s`` of CPU (Linux /proc) or has exited, or
    after 3 s of wall time where /proc is missing. A fixed sleep is not enough on a
    loaded machine: the signal may then arrive before the process has installed its
    handler."""
    stat = f"/proc/{proc.pid}/stat"
    if not os.path.exists(stat):  # pragma: no cover - not Linux
        time.sleep(3.0)
        return
    tick = os.sysconf("SC_CLK_TCK")
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline and proc.poll() is None:
        with open(stat) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        if (int(fields[11]) + int(fields[12])) / tick >= cpu_s:  # utime + stime
            return
        time.sleep(0.05)


def test_sigterm_in_a_real_plan_process(tmp_path):
    """A plan process killed with SIGTERM while it works leaves no temporary file."""
    out = tmp_path / "t.csv"
    proc = subprocess.Popen(
        # --tuning full takes > 10 s here, so the signal always arrives while it works.
        [
            sys.executable,
            "-m",
            "comfort_planner.cli.plan",
            AL,
            "-o",
            str(out),
            "--method",
            "all",
            "--tuning",
            "full",
        ],  # fmt: skip
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_cpu(proc, 1.5)  # past start-up (≈ 0.3 s of CPU), whatever the load
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # pragma: no cover
        proc.kill()
        pytest.fail("plan ignored SIGTERM")
    assert proc.returncode == 130, err  # handled like Ctrl-C, not killed by the signal
    assert "interrupted" in err and not out.exists()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith((".tmp", ".bak"))]
    assert leftovers == []


def test_check_outputs_library_function(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text(SHORT)
    hard = tmp_path / "hard.csv"
    os.link(src, hard)
    with pytest.raises(_errors.OutputError, match="is the input file"):
        _outputs.check_outputs([("-o", hard)], [src])  # a hard link to the input
    with pytest.raises(_errors.OutputError, match="no such folder"):
        _outputs.check_outputs([("-o", tmp_path / "none" / "x.csv")])
    _outputs.check_outputs(
        [("-o", tmp_path / "fresh.csv"), ("--report", tmp_path / "r.json")], [src]
    )
    with pytest.raises(UsageError):
        from comfort_planner.cli.common import check_outputs

        check_outputs("plan", [("-o", src)], [src])


def test_an_ignored_sighup_stays_ignored(capsys):
    """``nohup plan …``: SIGHUP is ignored by the caller, so closing the terminal must
    not interrupt the run (run_main turns SIGTERM/SIGHUP into an interrupt otherwise)."""
    import argparse
    import os
    import signal

    from comfort_planner.cli.common import run_main

    def run(args):
        os.kill(os.getpid(), signal.SIGHUP)  # ignored: the run goes on
        return 0

    def parser():
        return argparse.ArgumentParser(prog="demo")

    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        assert run_main("demo", parser, run, []) == 0
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)

    def terminated(args):
        os.kill(os.getpid(), signal.SIGTERM)  # not ignored: an interrupt, exit 130
        return 0

    assert run_main("demo", parser, terminated, []) == 130
    assert "demo: interrupted" in capsys.readouterr().err


def test_a_path_with_a_nul_character_is_an_input_error():
    """A path read from a campaign spec may hold a NUL: one line naming it, never the
    ValueError of os.open."""
    with pytest.raises(cio.InputError) as err:
        cio.read_input_text("route\0.csv", what="route")
    assert str(err.value) == "route\0.csv: cannot read route: the path contains a NUL character"
