"""Limits on scenario input, checked before it is parsed.

tomllib recurses once per level of nested arrays and inline tables (a few hundred levels raise
``RecursionError``) and takes quadratic time in the length of a dotted key (4,000 parts: 1 s),
so the text is scanned first: its size, its nesting and its dotted keys. After parsing, keys too
long to be a field are refused too. Every refusal is a ``ScenarioError`` saying which limit.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any, BinaryIO, TextIO

from ddmr.errors import ScenarioError, shown

__all__ = ["MAX_INPUT_BYTES", "MAX_NESTING", "MAX_KEY_LENGTH", "MAX_OVERRIDE_LENGTH",
           "decode_input", "read_limited", "check_size", "check_text", "check_tree"]

MAX_INPUT_BYTES = 1 << 20  # a scenario file or stdin: 1 MiB (built-ins are ~1 KiB)
MAX_NESTING = 32  # levels of tables, arrays and dotted-key parts (a scenario needs 4)
MAX_KEY_LENGTH = 128  # [characters] of one key (the longest field name is 17)
MAX_OVERRIDE_LENGTH = 4096  # [characters] of one --set item

_OUTSIDE = re.compile(r'"""|\'\'\'|["\'#.=,\n\[\]{}]')
_CLOSE = {'"""': re.compile(r'\\.|"""', re.S), "'''": re.compile("'''"),
          '"': re.compile(r'\\.|["\n]', re.S), "'": re.compile("['\n]")}


def decode_input(raw: bytes, origin: str) -> str:
    """UTF-8 ``raw`` as text (a leading byte-order mark dropped), at most ``MAX_INPUT_BYTES``."""
    if len(raw) > MAX_INPUT_BYTES:
        raise ScenarioError(f"{origin}: input larger than {MAX_INPUT_BYTES} bytes")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{origin}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                            f"{exc.start})") from None


def read_limited(stream: BinaryIO | TextIO, origin: str) -> str:
    """The text of ``stream`` (bytes decoded by ``decode_input``), reading at most one byte
    beyond the limit so that a huge input is refused without being held."""
    binary = getattr(stream, "buffer", stream)
    data = binary.read(MAX_INPUT_BYTES + 1)
    if isinstance(data, bytes):
        return decode_input(data, origin)
    return check_size(data, origin)


def check_size(text: str, origin: str) -> str:
    """``text`` without a leading byte-order mark, refused above the size limit or when it does
    not encode as UTF-8 (lone surrogates, which no file can hold)."""
    if len(text) > MAX_INPUT_BYTES:
        raise ScenarioError(f"{origin}: input larger than {MAX_INPUT_BYTES} bytes")
    try:
        size = len(text.encode("utf-8"))
    except UnicodeEncodeError as exc:
        raise ScenarioError(f"{origin}: not UTF-8 text (character {shown(exc.object[exc.start])}"
                            f" at offset {exc.start})") from None
    if size > MAX_INPUT_BYTES:
        raise ScenarioError(f"{origin}: input larger than {MAX_INPUT_BYTES} bytes")
    return text.removeprefix("\ufeff")


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def check_text(text: str, origin: str) -> str:
    """``text`` checked for size and encoding (``check_size``) and for nesting: brackets and
    braces at most ``MAX_NESTING`` deep, at most ``MAX_NESTING`` parts in a dotted key (strings
    and comments are skipped)."""
    text = check_size(text, origin)
    depth = dots = 0
    pos = 0
    while (match := _OUTSIDE.search(text, pos)) is not None:
        token, pos = match.group(), match.end()
        if token in _CLOSE:  # skip to the end of the string; unterminated: tomllib says so
            pos = _string_end(text, token, pos)
            if pos < 0:
                break
        elif token == "#":
            pos = text.find("\n", pos)
            if pos < 0:
                break
        elif token == ".":
            dots += 1  # outside strings a dot joins key parts (or is a float's point)
            if dots >= MAX_NESTING:
                raise ScenarioError(f"{origin}: a dotted key with more than {MAX_NESTING} parts "
                                    f"(at line {_line(text, pos)})")
        else:
            dots = 0
            if token in "[{":
                depth += 1
                if depth > MAX_NESTING:
                    raise ScenarioError(f"{origin}: tables or arrays nested more than "
                                        f"{MAX_NESTING} deep (at line {_line(text, pos)})")
            elif token in "]}":
                depth = max(depth - 1, 0)
    return text


def _string_end(text: str, opener: str, pos: int) -> int:
    """Index just past the string opened by ``opener`` before ``pos`` (at the newline that
    ends an unterminated one-line string), or -1 when a multi-line string never ends."""
    closer = _CLOSE[opener]
    while (match := closer.search(text, pos)) is not None:
        pos = match.end()
        token = match.group()
        if token == opener:
            return pos
        if token == "\n":  # a one-line string ends at the line (an error tomllib reports,
            return pos - 1  # unless a multi-line string closed with extra quotes: """a"""")
    return -1


def check_tree(data: Mapping[str, Any], origin: str) -> None:
    """Refuse parsed data nested deeper than ``MAX_NESTING`` or with a key longer than
    ``MAX_KEY_LENGTH`` (iteratively: a deep value must not exhaust the stack here)."""
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (Mapping, list)) and depth > MAX_NESTING:
            raise ScenarioError(f"{origin}: tables or arrays nested more than {MAX_NESTING} "
                                f"deep")
        if isinstance(node, Mapping):
            for key, value in node.items():
                if len(key) > MAX_KEY_LENGTH:
                    raise ScenarioError(f"{origin}: key {shown(key)} is longer than "
                                        f"{MAX_KEY_LENGTH} characters")
                stack.append((value, depth + 1))
        elif isinstance(node, list):
            stack.extend((item, depth + 1) for item in node)
