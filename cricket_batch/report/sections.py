"""A report's sections that other commands write (``cricket timestep --report``,
``cricket tuned --report``): found by their ``## `` heading, kept when the report is
regenerated without their study, replaced in place when their study writes them."""

from __future__ import annotations


def bounds(src: list[str], heading: str) -> tuple[int, int] | None:
    """The lines ``[i, j)`` of the section ``heading`` in a report's lines, or None."""
    try:
        i = src.index(heading)
    except ValueError:
        return None
    j = next((k for k in range(i + 1, len(src)) if src[k].startswith("## ")), len(src))
    return i, j


def existing(text: str, heading: str) -> list[str] | None:
    """A report's section ``heading`` (lines, a blank line first), or None."""
    src = text.split("\n")
    b = bounds(src, heading)
    if b is None:
        return None
    lines = src[b[0] : b[1]]
    while lines and not lines[-1].strip():
        lines.pop()
    return ["", *lines]


def splice(text: str, lines: list[str], heading: str) -> str:
    """``text`` (a report) with its section ``heading`` replaced by ``lines`` (the section
    up to the next ``## `` heading), or ``lines`` appended."""
    body = "\n".join(lines).strip("\n") + "\n"
    src = text.split("\n")
    b = bounds(src, heading)
    if b is None:
        return text.rstrip("\n") + "\n\n" + body
    i, j = b
    tail = "\n".join(src[j:])
    return "\n".join(src[:i]).rstrip("\n") + "\n\n" + body + ("\n" + tail if tail else "")
