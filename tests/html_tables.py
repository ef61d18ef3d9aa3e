"""A small reader of the workbench's HTML reports for tests (stdlib html.parser): headings, paragraphs, list items
and every table under the heading that precedes it."""

from __future__ import annotations

from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

_TEXT_TAGS = ("h1", "h2", "h3", "p", "li", "b")


@dataclass
class Page:
    """``blocks``: (tag, text) of headings, paragraphs and list items in document order; ``tables``: (caption =
    the last heading before it, rows of cell texts, the header row first)."""

    blocks: list[tuple[str, str]] = field(default_factory=list)
    tables: list[tuple[str, list[list[str]]]] = field(default_factory=list)

    def table(self, caption_start: str) -> list[dict[str, str]]:
        """The one table whose caption starts with ``caption_start``, as records keyed by the header."""
        found = [rows for cap, rows in self.tables if cap.startswith(caption_start)]
        assert len(found) == 1, f"{len(found)} tables captioned {caption_start!r}: {[c for c, _ in self.tables]}"
        head, *body = found[0]
        return [dict(zip(head, row, strict=True)) for row in body]

    def index(self, tag: str, text_start: str) -> int:
        """Position in ``blocks`` of the first ``tag`` block starting with ``text_start`` (-1 if none)."""
        return next((i for i, (t, x) in enumerate(self.blocks) if t == tag and x.startswith(text_start)), -1)


class _Reader(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.page = Page()
        self.caption = ""
        self.open: list[tuple[str, list[str]]] = []  # text tags open now, each with its text so far
        self.rows: list[list[str]] | None = None
        self.cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list) -> None:
        if tag == "table":
            self.rows = []
        elif tag == "tr" and self.rows is not None:
            self.rows.append([])
        elif tag in ("td", "th"):
            self.cell = []
        elif tag in _TEXT_TAGS and self.rows is None:
            self.open.append((tag, []))

    def handle_endtag(self, tag: str) -> None:
        if tag == "table" and self.rows is not None:
            self.page.tables.append((self.caption, self.rows))
            self.rows = None
        elif tag in ("td", "th") and self.cell is not None and self.rows is not None:
            self.rows[-1].append(" ".join("".join(self.cell).split()))
            self.cell = None
        elif self.open and tag == self.open[-1][0]:
            text = " ".join("".join(self.open.pop()[1]).split())
            self.page.blocks.append((tag, text))
            if tag in ("h2", "h3"):
                self.caption = text

    def handle_data(self, data: str) -> None:
        if self.cell is not None:
            self.cell.append(data)
        else:
            for _, buf in self.open:  # a <b> inside a <p>: the text of both
                buf.append(data)


def read_page(path: str | Path) -> Page:
    """The headings, texts and tables of an HTML report."""
    r = _Reader()
    r.feed(Path(path).read_text())
    return r.page
