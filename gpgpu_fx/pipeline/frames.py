"""Frame-numbered file patterns and frame sets, as oiiotool spells them.

Placeholders (exactly one per pattern):

- ``#`` is four digits, ``@`` one digit, and a run adds up: ``shot.#.exr`` and
  ``shot.@@@@.exr`` give ``shot.0007.exr``, ``shot.##.exr`` gives ``shot.00000007.exr``;
- printf style: ``shot.%04d.exr``, ``shot.%d.exr`` (no padding).

Frame sets: ``7``, ``1-100``, ``1-100x2`` (every second frame: 1, 3, ..., 99),
``1-100y2`` (the frames ``x2`` skips), ``10-1`` (the same frames as ``1-10``), and comma
lists of those, ``1,5,10-20``. Frames are integers (negative ones too: ``-5--1``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import UsageError

_PLACEHOLDER = re.compile(r"[#@]+|%0?(\d*)d")
_RANGE = re.compile(r"^(-?\d+)(?:-(-?\d+)(?:([xy])(\d+))?)?$")
MAX_FRAMES = 1_000_000  # a frame set larger than this is a typo, not a shot


@dataclass(frozen=True)
class FramePattern:
    """A path with one frame-number placeholder: ``head`` + number + ``tail``."""

    text: str
    head: str
    tail: str
    padding: int

    def path(self, frame: int) -> str:
        """The file name of ``frame``, zero padded to :attr:`padding` digits."""
        return f"{self.head}{int(frame):0{self.padding}d}{self.tail}"

    def on_disk(self) -> list[int]:
        """Frame numbers of the existing files that match, sorted."""
        folder = Path(self.head).parent if "/" in self.head else Path(".")
        stem = Path(self.head).name if "/" in self.head else self.head
        if "/" in self.tail or not folder.is_dir():
            return []
        rx = re.compile(re.escape(stem) + r"(-?\d+)" + re.escape(self.tail) + r"\Z")
        found = []
        for p in folder.iterdir():
            m = rx.match(p.name)
            if m and len(m.group(1).lstrip("-")) >= self.padding:
                found.append(int(m.group(1)))
        return sorted(found)


def pattern(text: str, what: str = "pattern") -> FramePattern:
    """Parse a frame pattern; a UsageError (one line, with the syntax) when it has no
    placeholder or more than one."""
    text = str(text)
    found = list(_PLACEHOLDER.finditer(text))
    if not found:
        raise UsageError(f"{what} {text!r} has no frame number placeholder; write it as "
                         "shot.#.exr (# = 4 digits), shot.@@@.exr (@ = 1 digit) or shot.%04d.exr")
    if len(found) > 1:
        raise UsageError(f"{what} {text!r} has {len(found)} frame placeholders; use one")
    m = found[0]
    tok = m.group(0)
    if tok.startswith("%"):
        pad = int(m.group(1) or 0)
        if pad > 32:
            raise UsageError(f"{what} {text!r}: padding {pad} is more than 32 digits")
    else:
        pad = 4 * tok.count("#") + tok.count("@")
    return FramePattern(text, text[: m.start()], text[m.end():], pad)


def has_placeholder(text: str) -> bool:
    """Whether ``text`` holds a frame-number placeholder."""
    return _PLACEHOLDER.search(str(text)) is not None


def frame_path(text: str, frame: int) -> str:
    """``text`` with its placeholder replaced by ``frame`` (oiiotool padding)."""
    return pattern(text).path(frame)


def parse_frames(text: str, option: str = "--frames") -> list[int]:
    """A frame set as a sorted list of unique frames; a UsageError names the bad part."""
    spec = str(text).replace(" ", "")
    if not spec:
        raise UsageError(f"{option} is empty; give frames such as 1-100, 1-100x2 or 1,5,10-20")
    frames: set[int] = set()
    for part in spec.split(","):
        m = _RANGE.match(part)
        if m is None:
            raise UsageError(f"cannot parse {option} {text!r}: {part!r} is not a frame, a range "
                             "A-B or a stepped range A-BxN (frames are whole numbers)")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
        lo, hi = min(a, b), max(a, b)
        step = int(m.group(4)) if m.group(4) else 1
        if step < 1:
            raise UsageError(f"cannot parse {option} {text!r}: the step in {part!r} must be >= 1")
        if hi - lo + 1 > MAX_FRAMES:
            raise UsageError(f"{option} {text!r} holds more than {MAX_FRAMES} frames")
        if m.group(3) == "y":  # the complement of xN within the range
            frames.update(f for f in range(lo, hi + 1) if (f - lo) % step)
        else:
            frames.update(range(lo, hi + 1, step))
        if len(frames) > MAX_FRAMES:
            raise UsageError(f"{option} {text!r} holds more than {MAX_FRAMES} frames")
    return sorted(frames)
