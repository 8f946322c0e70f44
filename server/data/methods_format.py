"""The Method and Results text as Markdown, LaTeX or Markdown for Pandoc's Word output.

The sections are written once, as :class:`Block` values holding plain Unicode text (the APA
lines of :mod:`perceptlab.analysis.report.apa` as they are); each format only changes the
markup: headings, lists, tables, the italics APA asks for on statistical symbols, and the
editor's notes (what only the researcher knows: ethics approval, payment, ...).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

Kind = Literal["h1", "h2", "p", "list", "table", "note"]
FORMATS = ("md", "tex", "docx-md")


@dataclass
class Block:
    """One heading, paragraph, bulleted list, table (``rows`` under ``header``) or note."""

    kind: Kind
    text: str = ""
    items: list[str] = field(default_factory=list)
    header: list[str] = field(default_factory=list)
    rows: list[list[str]] = field(default_factory=list)


# Statistical symbols APA sets in italics, where they stand before "(df)", "=" or "<":
# F(2, 18), t(9), p = .036, p < .001, M = 4.57, SD = 0.67, N = 10, n = 10.
_SYMBOL = re.compile(r"(?<![\w*\\])(F|t|p|M|SD|N|n)(?=\(|\s[=<>])")


def _italic_md(text: str) -> str:
    return _SYMBOL.sub(r"*\1*", text)


def markdown(blocks: list[Block], pandoc: bool = False) -> str:
    """Markdown: for reading and editing (``pandoc=False``), or Pandoc's Markdown to convert
    with ``pandoc methods.md -o methods.docx`` (a title block, η²G with Pandoc's super- and
    subscripts, table captions, notes highlighted)."""
    out: list[str] = []
    for block in blocks:
        if block.kind == "h1":
            if pandoc and not out:
                out.append(f"---\ntitle: {_yaml_text(block.text)}\n---")
            else:
                out.append(f"# {block.text}")
        elif block.kind == "h2":
            out.append(f"{'#' if pandoc else '##'} {block.text}")
        elif block.kind == "p":
            out.append(_inline_md(block.text, pandoc))
        elif block.kind == "note":
            note = _inline_md(block.text, pandoc)
            out.append(f"[Edit: {note}]{{.mark}}" if pandoc else f"> **Edit:** {note}")
        elif block.kind == "list":
            out.append("\n".join(f"- {_inline_md(item, pandoc)}" for item in block.items))
        elif block.kind == "table":
            out.append(_md_table(block, pandoc))
    return "\n\n".join(out) + "\n"


def _yaml_text(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _inline_md(text: str, pandoc: bool) -> str:
    text = _italic_md(text)
    if pandoc:  # Word shows η^2^~G~ as η with a superscript 2 and a subscript G
        text = text.replace("η²G", "η^2^~G~").replace("η²p", "η^2^~p~")
    return text


def _md_table(block: Block, pandoc: bool) -> str:
    def line(cells: list[str]) -> str:
        return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"

    lines = [line(block.header), "|" + "|".join("---" for _ in block.header) + "|"]
    lines += [line([_inline_md(c, pandoc) for c in row]) for row in block.rows]
    caption = _inline_md(block.text, pandoc)
    if pandoc:
        return "\n".join(lines) + f"\n\nTable: {caption}"
    return f"{caption}\n\n" + "\n".join(lines)


_TEX_ESCAPES = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}
_TEX_MATH = {
    "η²G": r"$\eta^2_G$",
    "η²p": r"$\eta^2_p$",
    "Δ": r"$\Delta$",
    "ψ": r"$\psi$",
    "×": r"$\times$",
    "−": r"$-$",
    "≥": r"$\geq$",
    "≤": r"$\leq$",
    "±": r"$\pm$",
    "σ²": r"$\sigma^2$",
    "²": r"\textsuperscript{2}",
}


def _tex_inline(text: str) -> str:
    text = "".join(_TEX_ESCAPES.get(char, char) for char in text)
    text = _SYMBOL.sub(r"\\textit{\1}", text)
    for plain, math in _TEX_MATH.items():
        text = text.replace(plain, math)
    return text.replace("“", "``").replace("”", "''")


def latex(blocks: list[Block]) -> str:
    """LaTeX to paste into a manuscript (``\\section`` and ``\\subsection``, itemize, tabular;
    UTF-8 input; notes in bold brackets)."""
    out: list[str] = []
    for block in blocks:
        if block.kind == "h1":
            out.append(f"\\section{{{_tex_inline(block.text)}}}")
        elif block.kind == "h2":
            out.append(f"\\subsection{{{_tex_inline(block.text)}}}")
        elif block.kind == "p":
            out.append(_tex_inline(block.text))
        elif block.kind == "note":
            out.append(f"\\textbf{{[Edit: {_tex_inline(block.text)}]}}")
        elif block.kind == "list":
            items = "\n".join(f"  \\item {_tex_inline(item)}" for item in block.items)
            out.append(f"\\begin{{itemize}}\n{items}\n\\end{{itemize}}")
        elif block.kind == "table":
            columns = "l" * len(block.header)
            head = " & ".join(_tex_inline(cell) for cell in block.header) + r" \\"
            body = "\n".join(
                "  " + " & ".join(_tex_inline(cell) for cell in row) + r" \\" for row in block.rows
            )
            out.append(
                "\\begin{table}[ht]\n\\centering\n"
                f"\\caption{{{_tex_inline(block.text)}}}\n"
                f"\\begin{{tabular}}{{{columns}}}\n\\hline\n  {head}\n\\hline\n{body}\n"
                "\\hline\n\\end{tabular}\n\\end{table}"
            )
    return "\n\n".join(out) + "\n"


def rendered(blocks: list[Block], fmt: str) -> str:
    """The blocks in the format ``fmt`` (one of :data:`FORMATS`)."""
    if fmt == "md":
        return markdown(blocks)
    if fmt == "docx-md":
        return markdown(blocks, pandoc=True)
    if fmt == "tex":
        return latex(blocks)
    raise ValueError(f"--format: one of {', '.join(FORMATS)}, not {fmt!r}")
