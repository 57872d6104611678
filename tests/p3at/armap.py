"""A reader of ARIA / MobileSim ``.map`` files for the tests, as strict as ARIA's on the header
lines (written from the rules ARIA's map reader applies, not from its code)."""

from __future__ import annotations

INT_ARGS = {"MinPos:": 2, "MaxPos:": 2, "LineMinPos:": 2, "LineMaxPos:": 2, "NumPoints:": 1,
            "NumLines:": 1, "Resolution:": 1}  # fmt: skip
BOOL_ARGS = ("PointsAreSorted:", "LinesAreSorted:")


def _ints(words: list[str], n: int, what: str) -> list[int]:
    """Exactly ``n`` integers, as ARIA's map reader takes its arguments (``getArgInt``)."""
    if len(words) != n:
        raise ValueError(f"{what} bad arguments, should be {n} integer(s): {words}")
    try:
        return [int(w) for w in words]
    except ValueError:
        raise ValueError(f"{what} bad argument, not an integer: {words}") from None


def read_armap(text: str) -> dict:
    """A ``.map`` read as ARIA's ArMap / ArMapScan read one, at least as strictly on the header:
    "2D-Map" first; MinPos / MaxPos / LineMinPos / LineMaxPos two integers; NumPoints and
    NumLines one integer each, and NumPoints at least 1 (AMRISim refuses 0: "ArMapScan:
    'NumPoints:' bad argument", issue 25); the sorted flags booleans; no unknown keyword
    before LINES; under LINES four integers a line, under DATA two a point, as many as the
    header says, every one within its bounds."""
    lines = text.splitlines()
    if not lines or lines[0] != "2D-Map":
        raise ValueError("not a map: the first line is not 2D-Map")
    head: dict[str, list] = {}
    section = None
    points, segments = [], []
    for ln in lines[1:]:
        words = ln.split()
        if not words:
            continue
        if words[0] in ("LINES", "DATA") and len(words) == 1:
            section = words[0]
        elif section == "LINES":
            segments.append(_ints(words, 4, "line"))
        elif section == "DATA":
            points.append(_ints(words, 2, "point"))
        elif words[0] in INT_ARGS:
            head[words[0]] = _ints(words[1:], INT_ARGS[words[0]], words[0])
        elif words[0] in BOOL_ARGS:
            if words[1:] not in (["true"], ["false"]):
                raise ValueError(f"{words[0]} bad arguments, should be a boolean")
            head[words[0]] = words[1] == "true"
        elif words[0] in ("Cairn:", "MapInfo:", "ObjectInfo:"):
            head.setdefault(words[0], []).append(words[1:])
        else:
            raise ValueError(f"unknown header line {ln!r}")
    if head.get("NumPoints:", [0])[0] < 1:
        raise ValueError("'NumPoints:' bad argument (AMRISim: Could not load map)")
    if len(points) != head["NumPoints:"][0] or len(segments) != head["NumLines:"][0]:
        raise ValueError("the header's counts are not those of DATA and LINES")
    (x0, y0), (x1, y1) = head["MinPos:"], head["MaxPos:"]
    (lx0, ly0), (lx1, ly1) = head["LineMinPos:"], head["LineMaxPos:"]
    if not all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in points):
        raise ValueError("a point lies outside MinPos .. MaxPos")
    if not all(lx0 <= v[i] <= lx1 and ly0 <= v[i + 1] <= ly1 for v in segments for i in (0, 2)):
        raise ValueError("a line lies outside LineMinPos .. LineMaxPos")
    return {"head": head, "points": points, "lines": segments}


