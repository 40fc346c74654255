"""A report as a list of blocks, rendered to Markdown and to one self-contained HTML file.

Blocks: headings, paragraphs, tables and figures. The HTML embeds every figure
(base64 PNG), so the file can be mailed or opened anywhere; the Markdown links
the PNGs beside it. Both renderings come from the same blocks, so their
numbers cannot drift apart.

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


@dataclasses.dataclass
class Report:
    title: str
    blocks: list[tuple] = dataclasses.field(default_factory=list)
    claims: list[dict] = dataclasses.field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("heading", level, text))

    def paragraph(self, template: str, **parts) -> None:
        """A paragraph: ``template`` filled with ``parts`` (Quote, Verdict, Text; a str is a Text)."""
        self.blocks.append(("paragraph", self._claim("paragraph", template, parts)))

    def bullets(self, items: list) -> None:
        """Bullets, each a template or a (template, parts) pair."""
        self.blocks.append(("bullets", [self._claim("bullet", *((item, {}) if isinstance(item, str) else item))
                                        for item in items]))

    def _claim(self, kind: str, template: str, parts: dict) -> str:
        parts = {name: Text(part) if isinstance(part, str) else part for name, part in parts.items()}
        text = template.format(**{name: part.text for name, part in parts.items()})
        section = next((block[2] for block in reversed(self.blocks) if block[0] == "heading"), "")
        self.claims.append({"section": section, "kind": kind, "template": template, "text": text,
                            "parts": {name: part.record() for name, part in parts.items()}})
        return text

    def table(self, header: list[str], rows: list[list]) -> None:
        self.blocks.append(("table", header, [[_cell(value) for value in row] for row in rows]))

    def figure(self, path: Path, caption: str) -> None:
        self.blocks.append(("figure", Path(path), caption))

    def markdown(self) -> str:
        lines = [f"# {self.title}", ""]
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
                lines.append("|" + "---|" * len(block[1]))
                lines += ["| " + " | ".join(row) + " |" for row in block[2]]
                lines.append("")
            elif kind == "figure":
                lines += [f"![{block[2]}]({block[1].name})", "", f"*{block[2]}*", ""]
        return "\n".join(lines)

    def html(self) -> str:
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for block in self.blocks:
            kind = block[0]
            if kind == "heading":
                body.append(f"<h{block[1]}>{_inline(block[2])}</h{block[1]}>")
            elif kind == "paragraph":
                body.append(f"<p>{_inline(block[1])}</p>")
            elif kind == "bullets":
                body.append("<ul>" + "".join(f"<li>{_inline(item)}</li>" for item in block[1]) + "</ul>")
            elif kind == "table":
                head = "".join(f"<th>{_inline(cell)}</th>" for cell in block[1])
                rows = "".join("<tr>" + "".join(f"<td>{_inline(cell)}</td>" for cell in row) + "</tr>"
                               for row in block[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            elif kind == "figure":
                data = base64.b64encode(block[1].read_bytes()).decode("ascii")
                body.append(f'<figure><img alt="{html.escape(block[2])}" src="data:image/png;base64,{data}">'
                            f"<figcaption>{_inline(block[2])}</figcaption></figure>")
        style = ("body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
                 "line-height:1.45}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
                 "td,th{border:1px solid #bbb;padding:3px 7px;text-align:right}th{background:#eee}"
                 "img{max-width:100%}figcaption{font-style:italic;color:#444}code{background:#f3f3f3}")
        return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
                f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")


def _cell(value) -> str:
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
