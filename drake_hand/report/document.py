"""A report as a list of blocks, rendered to Markdown and to one self-contained HTML file.

Blocks: headings, paragraphs, tables and figures. The HTML embeds every figure
(base64 PNG), so the file can be mailed or opened anywhere; the Markdown links
the PNGs beside it. Both renderings come from the same blocks, so their
numbers cannot drift apart.

A report reads from its findings down: `Report.finding` adds a sentence to the
summary at the top (a claim like any other, ending with a link to the section it
summarises), the table of contents lists every section with its anchor (the
GitHub slug of its heading, `anchor`), and in the HTML a long section (more than
`FOLD_WORDS` words or `FOLD_FIGURES` figures) shows its first paragraph and folds
the rest in a ``<details>`` element. Table cells may be a `Badge` (a verdict as a
coloured label) or a `Folded` text (its first sentence, the rest on demand).

Paragraphs and bullets are templates (`str.format` syntax, literal braces
doubled) filled with the parts of `drake_hand.report.claims`; each rendered
sentence keeps a record of its parts in `Report.claims` (what it quotes, from
which file, and which comparison chose its words), written beside the report
as ``claims.json``. Prose without parts is a definition or a statement about
the method, and its record says so by having none.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import re
from pathlib import Path

from drake_hand.report.claims import Text

# A section longer than this is folded in the HTML (its first paragraph stays visible).
FOLD_WORDS = 450
FOLD_FIGURES = 3
SUMMARY_TITLE = "Summary"
CONTENTS_TITLE = "Contents"
# Verdict badges: background colours of the claims tables.
BADGE_COLORS = {"supported": "#2e7d32", "contradicted": "#c62828", "untestable": "#757575",
                "partly": "#ef6c00"}


@dataclasses.dataclass(frozen=True)
class Badge:
    """A table cell shown as a coloured label (a claim's verdict)."""

    text: str

    def __str__(self) -> str:
        return self.text


@dataclasses.dataclass(frozen=True)
class Folded:
    """A long table cell: its first sentence shown, the whole text on demand (HTML ``<details>``)."""

    text: str

    @property
    def short(self) -> str:
        """The text up to its first "; " or ". " after 40 characters, at most about 120 characters."""
        match = re.search(r"[.;](\s)", self.text[40:])
        head = self.text if match is None else self.text[:40 + match.start() + 1]
        return head if len(head) <= 120 else self.text[:117].rsplit(" ", 1)[0] + " …"

    def __str__(self) -> str:
        return self.text


def anchor(heading: str) -> str:
    """The anchor of a heading as GitHub makes it: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@dataclasses.dataclass
class Report:
    title: str
    blocks: list[tuple] = dataclasses.field(default_factory=list)
    claims: list[dict] = dataclasses.field(default_factory=list)
    findings: list[tuple[str, str]] = dataclasses.field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("heading", level, text))

    def finding(self, template: str, section: str, **parts) -> None:
        """A sentence of the summary (a claim of section "Summary") about ``section``, the heading it
        links to; findings may be added at any time and are rendered first."""
        headings = [block[2] for block in self.blocks if block[0] == "heading"]
        if section not in headings:
            raise ValueError(f"internal error: a finding links to {section!r}, which is no heading (yet)")
        self.findings.append((self._claim("finding", template, parts, section=SUMMARY_TITLE), section))

    def sections(self) -> list[str]:
        """The level-2 headings, in order (the table of contents)."""
        return [block[2] for block in self.blocks if block[0] == "heading" and block[1] == 2]

    def paragraph(self, template: str, **parts) -> None:
        """A paragraph: ``template`` filled with ``parts`` (Quote, Verdict, Text; a str is a Text)."""
        self.blocks.append(("paragraph", self._claim("paragraph", template, parts)))

    def bullets(self, items: list) -> None:
        """Bullets, each a template or a (template, parts) pair."""
        self.blocks.append(("bullets", [self._claim("bullet", *((item, {}) if isinstance(item, str) else item))
                                        for item in items]))

    def _claim(self, kind: str, template: str, parts: dict, section: str | None = None) -> str:
        parts = {name: Text(part) if isinstance(part, str) else part for name, part in parts.items()}
        text = template.format(**{name: part.text for name, part in parts.items()})
        if section is None:
            section = next((block[2] for block in reversed(self.blocks) if block[0] == "heading"), "")
        self.claims.append({"section": section, "kind": kind, "template": template, "text": text,
                            "parts": {name: part.record() for name, part in parts.items()}})
        return text

    def table(self, header: list[str], rows: list[list]) -> None:
        self.blocks.append(("table", header, [[_cell(value) for value in row] for row in rows]))

    def figure(self, path: Path, caption: str) -> None:
        self.blocks.append(("figure", Path(path), caption))

    def _front_markdown(self) -> list[str]:
        lines = []
        if self.findings:
            lines += [f"## {SUMMARY_TITLE}", ""]
            lines += [f"- {text} ([more](#{anchor(section)}))" for text, section in self.findings] + [""]
        sections = self.sections()
        if sections:
            lines += [f"## {CONTENTS_TITLE}", ""] + [f"- [{title}](#{anchor(title)})" for title in sections] + [""]
        return lines

    def markdown(self) -> str:
        lines = [f"# {self.title}", ""] + self._front_markdown()
        for block in self.blocks:
            kind = block[0]
            if kind == "heading":
                lines += ["#" * block[1] + " " + block[2], ""]
            elif kind == "paragraph":
                lines += [block[1], ""]
            elif kind == "bullets":
                lines += [f"- {item}" for item in block[1]] + [""]
            elif kind == "table":
                lines.append("| " + " | ".join(block[1]) + " |")
                lines.append("|" + "".join("---|" if _numeric_column(block[2], k) is False else "---:|"
                                           for k in range(len(block[1]))))
                lines += ["| " + " | ".join(_markdown_cell(cell) for cell in row) + " |" for row in block[2]]
                lines.append("")
            elif kind == "figure":
                lines += [f"![{block[2]}]({block[1].name})", "", f"*{block[2]}*", ""]
        return "\n".join(lines)

    def html(self) -> str:
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        if self.findings:
            items = "".join(f'<li>{_inline(text)} <a class="more" href="#{anchor(section)}">more&nbsp;→</a></li>'
                            for text, section in self.findings)
            body.append(f'<section class="summary"><h2 id="{anchor(SUMMARY_TITLE)}">{SUMMARY_TITLE}</h2>'
                        f"<ul>{items}</ul></section>")
        sections = self.sections()
        if sections:
            items = "".join(f'<li><a href="#{anchor(title)}">{html.escape(title)}</a></li>' for title in sections)
            heading = f'<h2 id="{anchor(CONTENTS_TITLE)}">{CONTENTS_TITLE}</h2>'
            body.append(f'<nav>{heading}<ul class="toc">{items}</ul></nav>')
        for heading, content in _sections(self.blocks):
            if heading is not None:
                level, text = heading[1], heading[2]
                body.append(f'<h{level} id="{anchor(text)}">{_inline(text)}</h{level}>')
            rendered = [_html_block(block) for block in content]
            if heading is not None and _is_long(content):
                first = next((k for k, block in enumerate(content) if block[0] == "paragraph"), -1) + 1
                words = sum(_words(block) for block in content[first:])
                figures = sum(block[0] == "figure" for block in content[first:])
                body += rendered[:first]
                body.append(f"<details><summary>the whole section ({words} words, {figures} figures)</summary>"
                            + "".join(rendered[first:]) + "</details>")
            else:
                body += rendered
        badges = "".join(f".badge-{name}{{background:{color}}}" for name, color in BADGE_COLORS.items())
        style = ("body{font-family:system-ui,sans-serif;max-width:1040px;margin:2em auto;padding:0 1em;"
                 "line-height:1.45}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
                 "td,th{border:1px solid #bbb;padding:3px 7px;text-align:left;vertical-align:top}"
                 "td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#eee}"
                 "img{max-width:100%;height:auto}figure{margin:1em 0}figcaption{font-style:italic;color:#444}"
                 "code{background:#f3f3f3}.summary{background:#f5f8ff;border:1px solid #c9d6f0;border-radius:6px;"
                 "padding:0.2em 1.2em 0.6em}.summary li{margin:0.35em 0}a.more{font-size:0.85em;white-space:nowrap}"
                 "details{margin:0.5em 0 1em}details>summary{cursor:pointer;color:#1a4fa0;font-weight:600}"
                 ".badge{display:inline-block;color:#fff;border-radius:9px;padding:0 8px;font-size:0.85em;"
                 "font-weight:600;white-space:nowrap}" + badges
                 + "td details>summary{font-weight:normal;color:inherit}"
                 "ul.toc{columns:2;list-style:none;padding-left:0}h2{border-bottom:1px "
                 "solid #ddd;padding-bottom:0.2em;margin-top:1.6em}")
        return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
                f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")


def _sections(blocks: list[tuple]) -> list[tuple[tuple | None, list[tuple]]]:
    """(level-2 heading, the blocks up to the next one, sub-headings included) in order; the first
    heading may be None (the blocks before any section)."""
    sections: list[tuple[tuple | None, list[tuple]]] = [(None, [])]
    for block in blocks:
        if block[0] == "heading" and block[1] <= 2:
            sections.append((block, []))
        else:
            sections[-1][1].append(block)
    return [section for section in sections if section[0] is not None or section[1]]


def _words(block: tuple) -> int:
    if block[0] == "paragraph":
        return len(block[1].split())
    if block[0] == "bullets":
        return sum(len(item.split()) for item in block[1])
    if block[0] == "table":
        return sum(len(str(cell).split()) for row in block[2] for cell in row)
    return 0


def _is_long(content: list[tuple]) -> bool:
    return (sum(_words(block) for block in content) > FOLD_WORDS
            or sum(block[0] == "figure" for block in content) > FOLD_FIGURES)


_NUMBER = re.compile(r"^[-+−]?(\d[\d,]*\.?\d*|\.\d+)(e[-+]?\d+)?\s*%?$|^—$", re.IGNORECASE)


def _numeric_column(rows: list[list], column: int) -> bool:
    values = [row[column] for row in rows if column < len(row)]
    return bool(values) and all(isinstance(v, str) and _NUMBER.match(v.strip()) for v in values)


def _markdown_cell(cell) -> str:
    if isinstance(cell, Badge):
        return f"**{cell.text}**"
    return str(cell).replace("|", "\\|").replace("\n", " ")


def _html_cell(cell, numeric: bool) -> str:
    if isinstance(cell, Badge):
        name = re.sub(r"\W", "", cell.text.lower())
        return f'<td><span class="badge badge-{name}">{html.escape(cell.text)}</span></td>'
    if isinstance(cell, Folded) and cell.short != cell.text:
        return f"<td><details><summary>{_inline(cell.short)}</summary>{_inline(cell.text)}</details></td>"
    return f'<td class="n">{_inline(str(cell))}</td>' if numeric else f"<td>{_inline(str(cell))}</td>"


def _html_block(block: tuple) -> str:
    kind = block[0]
    if kind == "heading":
        return f'<h{block[1]} id="{anchor(block[2])}">{_inline(block[2])}</h{block[1]}>'
    if kind == "paragraph":
        return f"<p>{_inline(block[1])}</p>"
    if kind == "bullets":
        return "<ul>" + "".join(f"<li>{_inline(item)}</li>" for item in block[1]) + "</ul>"
    if kind == "table":
        numeric = [_numeric_column(block[2], k) for k in range(len(block[1]))]
        head = "".join(f"<th>{_inline(cell)}</th>" for cell in block[1])
        rows = "".join("<tr>" + "".join(_html_cell(cell, numeric[k]) for k, cell in enumerate(row)) + "</tr>"
                       for row in block[2])
        return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
    if kind == "figure":
        data = base64.b64encode(block[1].read_bytes()).decode("ascii")
        width = _png_width(block[1])
        size = f' width="{width}"' if width else ""
        return (f'<figure><img alt="{html.escape(block[2])}"{size} src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline(block[2])}</figcaption></figure>")
    raise ValueError(f"internal error: unknown block {kind!r}")


def _png_width(path: Path) -> int | None:
    """The pixel width of a PNG (its IHDR chunk), so that the page shows it at its own size or smaller."""
    header = path.read_bytes()[:24]
    if header[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    return int.from_bytes(header[16:20], "big")


def _cell(value):
    if isinstance(value, (Badge, Folded)):
        return value
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _inline(text: str) -> str:
    """Escapes HTML, then renders `code`, **bold**, *italic* and [text](link) of our Markdown subset."""
    text = html.escape(text)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", text)
    text = re.sub(r"\*([^*]+)\*", r"<i>\1</i>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', text)
