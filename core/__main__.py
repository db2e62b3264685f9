# SPDX-License-Identifier: GPL-3.0-or-later
"""Command line: ``python -m core solve INPUT.json`` prints the result as JSON.

``adjust INPUT.json`` does the same for a block of photos; ``odm-gcp INPUT.json CRS`` prints the
block's control points as OpenDroneMap's gcp_list.txt (core/formats/odm_export.py), CRS being its
coordinate system (e.g. EPSG:32633).

On bad input nothing is printed on stdout, one line starting with ``error:`` goes to stderr and the
exit code is 2. INPUT.json may be ``-`` for standard input. At most MAX_INPUT_BYTES are read (an
endless stream ends there); numbers with more digits than a double holds, nesting deeper than the
parser's recursion, a closed or full output: each is one ``error:`` line, never a traceback.
"""

import contextlib
import json
import os
import sys
import warnings

from .block import adjust_json
from .contract import solve_json
from .errors import ResectionError
from .formats.bounded_read import read_bounded, size_text
from .formats.odm_export import height_note, odm_gcp_text
from .formats.text_table import UTF16_BOMS

USAGE = (
    "usage: python -m core solve|adjust INPUT.json, or python -m core odm-gcp INPUT.json CRS   "
    "(INPUT.json may be - for standard input)"
)
# 32 MiB: about 230,000 points (README: measured times). Larger input is refused before it is parsed.
MAX_INPUT_BYTES = 32 * 1024 * 1024
# Integer literals longer than this cannot be a coordinate (a double holds at most ~309 digits):
# they are read as 10**MAX_INT_DIGITS, which the contract refuses as too large, with the field's name
# (Python itself refuses to convert more than 4300 digits).
MAX_INT_DIGITS = 320


def _fail(message):
    text = " ".join(str(message).split())
    if len(text) > 2000:
        text = text[:2000] + " ..."
    # Without a usable stderr the exit code still says it.
    with contextlib.suppress(OSError, AttributeError, ValueError):
        print(f"error: {text}", file=sys.stderr, flush=True)
    return 2


def _parse_int(text):
    digits = text.lstrip("+-")
    if len(digits) > MAX_INT_DIGITS:
        return -(10**MAX_INT_DIGITS) if text.startswith("-") else 10**MAX_INT_DIGITS
    return int(text)


def _read(path, limit):
    """The input text (at most limit + 1 bytes are read); ResectionError when it cannot be read."""
    stream = None
    if path == "-":
        if sys.stdin is None:
            raise ResectionError("cannot read standard input: it is closed")
        stream = sys.stdin.buffer
    where = "standard input" if path == "-" else path

    def too_large():
        return ResectionError(
            f"{where} is larger than the limit of {size_text(limit)} for an input file: "
            "split the points over several photos, or thin them out"
        )

    data = read_bounded(path, limit, too_large, stream)
    utf16 = data[:2] in UTF16_BOMS  # PowerShell's ">" writes UTF-16 with its byte-order mark
    try:
        return data.decode("utf-16" if utf16 else "utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ResectionError(
            f"{where} is not {'UTF-16' if utf16 else 'UTF-8'} text (byte {exc.start + 1} is not valid): "
            "save it as UTF-8"
        ) from None


def _parse(text, path):
    try:
        return json.loads(text, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise ResectionError(
            f"{path} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise ResectionError(f"{path} is nested too deeply to be a resection input") from None
    except ValueError as exc:  # e.g. an over-long number
        raise ResectionError(f"{path} is not valid JSON: {exc}") from None


def _write(text):
    if sys.stdout is None:
        raise ResectionError("cannot write the result: standard output is closed")
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except (OSError, ValueError) as exc:
        # Leave nothing for the interpreter's final flush to fail on (it would print a traceback).
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ResectionError(f"cannot write the result to standard output: {reason}") from None


def run(args):
    if len(args) == 3 and args[0] == "odm-gcp":
        data = _parse(_read(args[1], MAX_INPUT_BYTES), args[1])
        _write(odm_gcp_text(data, args[2]))
        note = height_note(args[2])
        if note:
            print(f"note: {note}", file=sys.stderr)
        return
    if len(args) != 2 or args[0] not in ("solve", "adjust"):
        raise ResectionError(USAGE)
    path = args[1]
    data = _parse(_read(path, MAX_INPUT_BYTES), path)
    result = adjust_json(data) if args[0] == "adjust" else solve_json(data)
    _write(json.dumps(result, indent=2) + "\n")


def main(argv=None):
    args = sys.argv[1:] if argv is None else argv
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's RuntimeWarnings never reach stderr
        try:
            run(args)
        except ResectionError as exc:
            return _fail(exc)
        except RecursionError:
            return _fail("the input is nested too deeply to be a resection input")
        except MemoryError:
            return _fail("the input is too large for the memory of this computer")
        except Exception as exc:  # a bug: still one line, and the user can report it
            return _fail(f"internal error ({type(exc).__name__}: {exc}); please report it with the input")
    return 0


if __name__ == "__main__":
    sys.exit(main())
