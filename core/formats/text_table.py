# SPDX-License-Identifier: GPL-3.0-or-later
"""Survey text: data lines, fields, numbers, and one error that lists every bad line.

The tokenizer of the survey files (point_tables.py, odm_gcp.py). A line's fields are separated by a
comma, a semicolon, a tab or runs of blanks, detected once per file from its first data lines; a
field in double quotes may contain the separator (``""`` is a quote inside quotes). Blank lines and
lines starting with ``#`` are skipped, CR-LF line ends, a byte-order mark and a Ctrl-Z after the last
line are fine; bytes are UTF-8, or UTF-16 (with its byte-order mark, or told by its zero bytes);
Excel's first line ``sep=;`` names the separator.

Numbers are plain decimals read with Python's ``float`` on the original text, so float64 values
such as UTM coordinates survive exactly. Decimal commas (``1,5``), thousands separators and
non-finite values are refused, each with the text to write instead. A file is read whole or not at
all: every malformed line is collected, with its line number, into one :class:`ResectionError`.
"""

import math
import re

from ..errors import ResectionError
from .bounded_read import read_bounded, size_text

# Larger survey files are refused before they are parsed: 8 MiB is about 130,000 points, read in a
# few seconds (README, "What happens when things go wrong").
MAX_SURVEY_BYTES = 8 * 1024 * 1024
# The number of problem lines a message lists before "and N more lines".
MAX_LISTED = 10
# Reading stops after this many bad lines: the message lists ten, and reading on through an 8 MiB
# file of empty fields took 30 s.
MAX_PROBLEM_LINES = 1000
# The number of data lines (header included) that decide a file's separator.
SAMPLE_LINES = 5
# What a refusal of a file adds after "could not read the <what>": a file is read whole or not at all.
NOTHING_IMPORTED = " (nothing was imported)"

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_DECIMAL_COMMA = re.compile(r"[+-]?[0-9]*,[0-9]+(?:[eE][+-]?[0-9]+)?")
_THOUSANDS_COMMA = re.compile(r"[+-]?[0-9]{1,3}(?:,[0-9]{3})+\.[0-9]*")
_THOUSANDS_DOT = re.compile(r"[+-]?[0-9]{1,3}(?:\.[0-9]{3})+,[0-9]*")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_BLANKS = re.compile(r"[ \t]+")
# UTF-16's byte-order marks, little- and big-endian: Excel's "Unicode Text", PowerShell's ">" redirection.
UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")
# Excel's first line "sep=;" names the separator (it writes and reads it; other tools copy it).
_EXCEL_SEP = re.compile(r"sep=(.?)", re.IGNORECASE)
# CP/M's and MS-DOS's end-of-file mark (Ctrl-Z, SUB, 0x1A), which DOS tools and old data collectors'
# transfer programs (Leica's GSI among them) write after the last line; a trailing one ends the text.
_DOS_EOF = "\x1a"
# The longest text a message quotes whole; longer ones are cut (a field of a damaged file can be
# megabytes long, which no message box shows).
_SHOWN_CHARS = 40


class LineError(Exception):
    """A problem with one line (or one field of it); collected with the line number."""


def _file(what):
    """ "the control points file", "the GCP file": what a message calls the file of `what`."""
    return what if what.endswith("file") else f"{what} file"


def _too_large(what, where=""):
    return ResectionError(
        f"the {_file(what)}{where} is larger than {size_text(MAX_SURVEY_BYTES)}, the limit for "
        "one import: split it, or keep the points this photo sees"
    )


def refuse_too_large(text, what):
    """ResectionError when a survey text (str or bytes) is longer than MAX_SURVEY_BYTES."""
    if isinstance(text, (str, bytes, bytearray)) and len(text) > MAX_SURVEY_BYTES:
        raise _too_large(what)


def read_file(path, what="survey"):
    """The bytes of a survey file, reading at most MAX_SURVEY_BYTES + 1; ResectionError, never OSError."""
    return read_bounded(path, MAX_SURVEY_BYTES, lambda: _too_large(what, f" {path}"))


def data_lines(text, what, comments=None):
    """(line number, line) of every data line: no blank lines, no comments; CR-LF and BOM removed.

    A list given as ``comments`` receives (line number, text after the #) of every comment line.
    """
    refuse_too_large(text, what)
    if isinstance(text, (bytes, bytearray)):
        text = decoded(bytes(text), what)
    if not isinstance(text, str):
        raise ResectionError(f"the {what} must be given as text, got {type(text).__name__}")
    if text.startswith("\ufeff"):
        text = text[1:]
    if text.rstrip().endswith(_DOS_EOF):
        text = text.rstrip().rstrip(_DOS_EOF)
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    out = []
    for number, line in enumerate(text.split("\n"), 1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            out.append((number, line))
        elif stripped and comments is not None:
            comments.append((number, stripped[1:]))
    return out


def _utf16_without_bom(data):
    """ "utf-16-le" or "utf-16-be" for bytes that are UTF-16 text without a byte-order mark (a .NET
    or Java program's "Unicode" output): the high byte of most characters zero, on one side only;
    else None. No UTF-8 text holds a zero byte."""
    if len(data) < 2 or len(data) % 2 or b"\0" not in data:
        return None
    even, odd = data[0::2].count(0), data[1::2].count(0)
    if odd >= len(data) // 4 and even == 0:
        return "utf-16-le"
    if even >= len(data) // 4 and odd == 0:
        return "utf-16-be"
    return None


def decoded(data, what):
    """The text of a file's bytes: UTF-8 (with or without a byte-order mark), or UTF-16 when it starts
    with UTF-16's byte-order mark (Excel's "Unicode Text", Notepad's "Unicode") or has the zero bytes
    of UTF-16 text without one."""
    encoding = "utf-16" if data[:2] in UTF16_BOMS else _utf16_without_bom(data)
    if encoding:
        try:
            return data.decode(encoding)
        except UnicodeDecodeError:
            raise ResectionError(
                f"the {_file(what)} starts as UTF-16 text but is damaged: save it as UTF-8"
            ) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ResectionError(
            f"the {_file(what)} is not UTF-8 text (line {line}, byte {exc.start + 1} is not valid; "
            "Windows-1252 or Latin-1?): save it as UTF-8 (in Excel: CSV UTF-8)"
        ) from None
    if "\0" in text:  # no text holds a zero byte: a binary file, or damaged UTF-16
        line = text.count("\n", 0, text.index("\0")) + 1
        raise ResectionError(
            f"the {_file(what)} is not text: line {line} holds a NUL (zero) byte (a binary file, or "
            "damaged UTF-16 text?): save it as UTF-8 text"
        )
    return text


def declared_separator(lines, what):
    """(True, separator, lines without it) when the first data line is Excel's ``sep=;``, which names
    the file's separator (',', ';', '\\t' or None for blanks); else (False, None, lines)."""
    declared = _EXCEL_SEP.fullmatch(lines[0][1].strip(" \r\n")) if lines else None
    if declared is None:
        return False, None, lines
    number = lines[0][0]
    sep = declared.group(1)
    if sep not in (",", ";", "\t", " ", ""):
        raise ResectionError(
            f"the {what} file declares the separator {sep!r} (line {number}): separate the values with "
            "commas, semicolons, tabs or blanks"
        )
    return True, (None if sep in (" ", "") else sep), lines[1:]


def split_fields(line, sep):
    """The fields of one line as (text, quoted) pairs; sep is ',', ';', '\\t' or None (blanks)."""
    if '"' not in line:  # the common case, in one pass of str.split (large files)
        if sep is not None:
            return [(part.strip(), False) for part in line.split(sep)]
        parts = _BLANKS.split(line.strip(" \t"))
        return [] if parts == [""] else [(part.strip(), False) for part in parts]
    blanks = " " if sep == "\t" else " \t"
    fields = []
    i, n = 0, len(line)
    while True:
        while i < n and line[i] in blanks:
            i += 1
        if sep is None and i >= n:
            break
        if i < n and line[i] == '"':
            parts, j = [], i + 1
            while True:
                k = line.find('"', j)
                if k < 0:
                    raise LineError('a quote (") is not closed: close it on the same line')
                parts.append(line[j:k])
                if k + 1 < n and line[k + 1] == '"':
                    parts.append('"')
                    j = k + 2
                    continue
                i = k + 1
                break
            text, quoted = "".join(parts), True
            after = i
            while i < n and line[i] in blanks:
                i += 1
            if i < n and line[i] != sep and not (sep is None and i > after):
                raise LineError(f"text follows the closing quote of {text!r}: put the whole field in quotes")
        else:
            start = i
            while i < n and (line[i] not in blanks if sep is None else line[i] != sep):
                i += 1
            text, quoted = line[start:i].strip(), False
        fields.append((text, quoted))
        if sep is not None:
            if i >= n:
                break
            i += 1  # past the separator
    return fields


def shown(text):
    """The text for a message: whole up to _SHOWN_CHARS, else its ends and its length."""
    if len(text) <= _SHOWN_CHARS:
        return text
    half = _SHOWN_CHARS // 2
    return f"{text[:half]}...{text[-half:]} ({len(text)} characters)"


def non_finite(text):
    """True for a text of NaN or infinity ("nan", "-inf", "Infinity"): a number gone wrong, not a word."""
    return _NON_FINITE.fullmatch(text.strip()) is not None


def numeric_like(text):
    """A number, or what a number would look like with a decimal comma (for detection)."""
    t = text.strip()
    return bool(_NUMBER.fullmatch(t) or _DECIMAL_COMMA.fullmatch(t))


def detect_separator(lines, is_column_name):
    """The separator whose split of the first lines gives the most numbers and column names.

    lines: :func:`data_lines`; is_column_name(text): True for a header name the table knows.

    Ties go to the first of semicolon, tab, comma, blanks: a semicolon or tab file may hold decimal
    commas (which are then refused), and names with blanks are common in all of them. Tabs that split
    every first line into the same number of fields are the separator: blanks (which include tabs)
    would also split a name with blanks, and count its words as more fields (Excel's "Unicode Text").
    """
    sample = [line for _, line in lines[:SAMPLE_LINES]]
    tabbed = all("\t" in line and '"' not in line for line in sample)
    if tabbed and len({len(line.strip(" ").split("\t")) for line in sample}) == 1:
        return "\t"
    best, best_score = None, -1
    for sep in (";", "\t", ",", None):
        score = 0
        for _, line in lines[:SAMPLE_LINES]:
            try:
                fields = split_fields(line, sep)
            except LineError:
                continue
            score += sum(1 for text, _ in fields if numeric_like(text) or is_column_name(text))
        if score > best_score:
            best, best_score = sep, score
    return best


def parse_number(text, label):
    """float(text) for a plain decimal number, else LineError saying what is wrong and what to do."""
    t = text.strip()
    if len(t) > _SHOWN_CHARS and not _NUMBER.fullmatch(t):
        raise LineError(f"{label} {shown(t)!r} is not a number")
    if not t:
        raise LineError(f"{label} is empty: give a number")
    if _NUMBER.fullmatch(t):
        value = float(t)
        if not math.isfinite(value):
            raise LineError(f"{label} {shown(t)} is too large for a number")
        return value
    if _NON_FINITE.fullmatch(t):
        raise LineError(f"{label} is {t!r}, not a finite number: give its value")
    if _DECIMAL_COMMA.fullmatch(t):
        fixed = t.replace(",", ".")
        raise LineError(f"{label} {t!r} has a decimal comma: write it with a decimal point ({fixed})")
    if _THOUSANDS_DOT.fullmatch(t):
        fixed = t.replace(".", "").replace(",", ".")
        raise LineError(
            f"{label} {t!r} has a decimal comma and thousands separators: write it as {fixed} "
            "(decimal point, no separators)"
        )
    if _THOUSANDS_COMMA.fullmatch(t):
        raise LineError(f"{label} {t!r} has thousands separators: write it as {t.replace(',', '')}")
    raise LineError(f"{label} {t!r} is not a number")


def raise_problems(what, problems, intro=None, stopped=None):
    """Raise one ResectionError listing every (line, message), grouped by line; nothing if none.

    The message starts with `intro`, by default "could not read the <what>" and NOTHING_IMPORTED;
    `stopped`: the line where reading stopped after MAX_PROBLEM_LINES bad lines.
    """
    if not problems:
        return
    by_line = {}
    for number, message in sorted(problems, key=lambda p: p[0]):
        by_line.setdefault(number, []).append(message)
    entries = [f"line {number}: " + "; ".join(messages) for number, messages in by_line.items()]
    intro = intro or f"could not read the {what}{NOTHING_IMPORTED}"
    if len(entries) == 1:
        raise ResectionError(f"{intro}: {entries[0]}")
    shown = entries[:MAX_LISTED]
    if stopped is None:
        text = f"{intro}, {len(entries)} lines have problems:\n"
    else:
        text = f"{intro}; reading stopped at line {stopped}, after {len(entries)} lines with problems:\n"
    text += "\n".join("  " + e for e in shown)
    rest = len(entries) - len(shown)
    if rest:
        text += f"\n  and {rest} more line{'s' if rest > 1 else ''}"
    raise ResectionError(text)
