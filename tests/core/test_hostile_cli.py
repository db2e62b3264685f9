# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line under absurd but valid JSON and broken streams: exit 2, one 'error:' line.

Every case asserts what a user sees: the exit code, nothing on stdout, exactly one stderr line that
starts with 'error:' and names the cause, and no traceback or numpy warning.
"""

import copy
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import __main__ as cli

ROOT = Path(__file__).resolve().parents[2]
CASA = json.loads((ROOT / "examples" / "casa_grande.json").read_text())


def _run(args, stdin=None, **kwargs):
    return subprocess.run(
        [sys.executable, "-m", "core", *args],
        cwd=ROOT,
        input=stdin,
        capture_output="stdout" not in kwargs,
        timeout=120,
        **kwargs,
    )


def _one_error(proc, *words):
    """Exit 2, no stdout, one stderr line 'error: ...' containing every word; returns the line."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    if proc.stdout is not None:
        assert proc.stdout in (b"", "")
    err = proc.stderr.decode() if isinstance(proc.stderr, bytes) else proc.stderr
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and "Warning" not in err and "internal error" not in err
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def _file(tmp_path, text):
    path = tmp_path / "in.json"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("digits", [310, 400, 5000, 100_000])
@pytest.mark.parametrize("field", ["focal_length", "weight", "world"])
def test_integers_with_hundreds_of_digits(tmp_path, digits, field):
    data = copy.deepcopy(CASA)
    text = json.dumps(data)
    huge = "9" * digits
    if field == "focal_length":
        text = text.replace(f'"focal_length": {data["focal_length"]}', f'"focal_length": {huge}')
    elif field == "weight":
        text = text.replace('"name": "AE-46"', f'"name": "AE-46", "weight": -{huge}')
    else:
        w = data["points"][0]["world"]
        text = text.replace(json.dumps(w), f"[{huge}, {w[1]}, {w[2]}]")
    assert huge in text
    _one_error(_run(["solve", _file(tmp_path, text)]), "too large")


@pytest.mark.parametrize("depth", [500, 5000, 200_000])
def test_nesting_thousands_of_levels_deep(tmp_path, depth):
    text = json.dumps(dict(CASA, focal_length="PLACEHOLDER")).replace(
        '"PLACEHOLDER"', "[" * depth + "]" * depth
    )
    line = _one_error(_run(["solve", _file(tmp_path, text)]))
    assert ("nested too deeply" in line) or ("focal_length must be a number" in line)
    assert len(line) < 300  # the value is not echoed whole


@pytest.mark.parametrize("value", [1e200, -1e300, 1e13])
def test_an_initial_position_far_beyond_any_coordinate(tmp_path, value):
    data = dict(CASA, initial={"position": [value, 0.0, 0.0], "omega_phi_kappa": [0.0, 0.0, 0.0]})
    _one_error(_run(["solve", _file(tmp_path, json.dumps(data))]), "initial position", "too large")


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e-120])
def test_coordinates_at_the_edge_of_double_precision_are_named_so(tmp_path, scale):
    data = copy.deepcopy(CASA)
    for p in data["points"]:
        p["world"] = [c * scale for c in p["world"]]
    line = _one_error(_run(["solve", _file(tmp_path, json.dumps(data))]), "too small", "double precision")
    assert "same world coordinates" not in line


def _closing(fd):
    """A preexec_fn that closes one standard stream of the child."""
    return lambda: os.close(fd)


def test_closed_stdin():
    proc = subprocess.run(
        [sys.executable, "-m", "core", "solve", "-"],
        cwd=ROOT,
        capture_output=True,
        timeout=60,
        preexec_fn=_closing(0),
    )
    _one_error(proc, "standard input", "closed")


def test_closed_stdout():
    proc = subprocess.run(
        [sys.executable, "-m", "core", "solve", "examples/casa_grande.json"],
        cwd=ROOT,
        stderr=subprocess.PIPE,
        timeout=60,
        preexec_fn=_closing(1),
    )
    _one_error(proc, "standard output", "closed")


def test_a_full_disk():
    with open("/dev/full", "w") as full:
        proc = _run(["solve", "examples/casa_grande.json"], stdout=full, stderr=subprocess.PIPE)
    _one_error(proc, "cannot write the result", "No space left on device")


def test_an_endless_input_stream_stops_at_the_limit():
    """`yes | python -m core solve -`: the read stops at the documented limit."""
    yes = subprocess.Popen(["yes"], stdout=subprocess.PIPE)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "core", "solve", "-"],
            cwd=ROOT,
            stdin=yes.stdout,
            capture_output=True,
            timeout=120,
        )
    finally:
        yes.kill()
        yes.wait()
    _one_error(proc, "larger than the limit of 32 MiB")


class _EndlessStdin:
    """A stdin whose buffer never ends; counts what was read."""

    def __init__(self):
        self.read_bytes = 0
        self.buffer = self

    def read(self, n=-1):
        assert n > 0, "an unbounded read of an endless stream"
        self.read_bytes += n
        return b" " * n


def test_at_most_limit_plus_one_bytes_are_read(monkeypatch, capsys):
    stdin = _EndlessStdin()
    monkeypatch.setattr(sys, "stdin", stdin)
    monkeypatch.setattr(cli, "MAX_INPUT_BYTES", 1000)
    assert cli.main(["solve", "-"]) == 2
    assert stdin.read_bytes == 1001
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: standard input is larger than the limit")


def test_a_file_above_the_limit_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "MAX_INPUT_BYTES", 4096)
    path = tmp_path / "big.json"
    path.write_text(json.dumps(CASA) + " " * 5000)
    assert cli.main(["solve", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and str(path) in err and "larger than the limit" in err


def test_nan_and_infinity_literals(tmp_path):
    for literal in ("NaN", "Infinity", "-Infinity"):
        text = json.dumps(CASA).replace(
            f'"focal_length": {CASA["focal_length"]}', f'"focal_length": {literal}'
        )
        _one_error(_run(["solve", _file(tmp_path, text)]), "focal_length")


def test_not_utf8_and_missing_file(tmp_path):
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"image_units": "mm", "x": "\xe9"}')
    _one_error(_run(["solve", str(path)]), "not UTF-8")
    _one_error(_run(["solve", str(tmp_path / "nowhere.json")]), "cannot read", "No such file")
    _one_error(_run(["solve", str(tmp_path)]), "cannot read")


# Random invalid input, in process (a subprocess per example would take minutes): the same main().
json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


def _mutations():
    """Valid input with one value replaced by anything JSON can hold."""
    keys = ["image_units", "image_size", "focal_length", "principal_point", "points", "initial", "solve"]
    return st.tuples(st.sampled_from(keys), json_values, st.sampled_from(["top", "point", "world"]))


@settings(max_examples=300)
@given(st.one_of(json_values.map(lambda v: ("whole", v, None)), _mutations()))
def test_random_invalid_input_gives_one_error_line(tmp_path_factory, case):
    key, value, where = case
    data = copy.deepcopy(CASA)
    if key == "whole":
        data = value
    elif where == "top":
        data[key] = value
    elif where == "point":
        data["points"][0][key if key != "image_units" else "name"] = value
    else:
        data["points"][1]["world"] = value
    try:
        text = json.dumps(data, allow_nan=True)
    except ValueError:
        return
    stdout, stderr = io.StringIO(), io.StringIO()
    old = sys.stdin, sys.stdout, sys.stderr
    sys.stdin = io.TextIOWrapper(io.BytesIO(text.encode()))
    sys.stdout, sys.stderr = stdout, stderr
    try:
        code = cli.main(["solve", "-"])
    finally:
        sys.stdin, sys.stdout, sys.stderr = old
    if code == 0:  # the mutation happened to be valid: a full JSON result
        assert stderr.getvalue() == ""
        assert "position" in json.loads(stdout.getvalue())
        return
    assert code == 2 and stdout.getvalue() == ""
    lines = stderr.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert "internal error" not in lines[0]
