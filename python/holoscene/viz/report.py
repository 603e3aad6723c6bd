"""One self-contained HTML page (``holoscene demo``'s ``report.html``): sections with short explanations,
figures embedded as base64 PNG data URIs, metric tables, and a table of contents. No external file, script or
style sheet is referenced, so the page can be mailed or archived as is.

    rep = HtmlReport("holoscene demo", "what this page shows")
    sec = rep.section("stereo", "Stereo", "SGM on ...")
    sec.figure(rgb_image, "caption")          # (H, W, 3) RGB uint8, or PNG bytes, or a matplotlib figure
    sec.table(["method", "bad-2 [%]"], [["SGM", 3.5]], "caption")
    html = rep.render()
"""
from __future__ import annotations

import base64
import html
import io
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["HtmlReport", "ReportSection", "png_bytes", "figure_png", "format_cell"]

_CSS = """
body{font-family:-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;margin:0;background:#f4f5f7;color:#222;
line-height:1.45}
main{max-width:1280px;margin:0 auto;padding:24px 32px 64px}
h1{font-size:30px;margin:8px 0 4px}h2{font-size:23px;border-bottom:2px solid #2b6cb0;padding-bottom:4px;
margin-top:40px}h3{font-size:17px;margin:22px 0 6px;color:#2b4c7e}
p.lead{font-size:16px;color:#444}section{background:#fff;border-radius:8px;padding:4px 24px 20px;
margin:20px 0;box-shadow:0 1px 3px rgba(0,0,0,.12)}
nav{background:#fff;border-radius:8px;padding:10px 24px;box-shadow:0 1px 3px rgba(0,0,0,.12)}
nav ol{columns:2;margin:6px 0}nav a{color:#2b6cb0;text-decoration:none}
.figs{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}
figure{margin:8px 0;flex:1 1 360px;max-width:100%}figure.wide{flex-basis:100%}
figure img{max-width:100%;border:1px solid #ddd;border-radius:4px;image-rendering:auto}
figcaption{font-size:13px;color:#555;margin-top:4px}
table{border-collapse:collapse;margin:8px 0 4px;font-size:14px}
th,td{padding:4px 10px;border-bottom:1px solid #e2e2e2;text-align:left}
th{background:#2b6cb0;color:#fff;font-weight:600}tr:nth-child(even) td{background:#f7f9fc}
td.num{text-align:right;font-variant-numeric:tabular-nums}
caption{caption-side:bottom;font-size:13px;color:#555;text-align:left;padding-top:4px}
pre{background:#f0f2f5;padding:10px;border-radius:4px;overflow-x:auto;font-size:12px;max-height:360px}
code{background:#eef1f5;padding:0 3px;border-radius:3px}
"""


def png_bytes(image: np.ndarray) -> bytes:
    """PNG encoding of an (H, W) grey or (H, W, 3) RGB uint8 image."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)) or img.size == 0:
        raise ValueError(f"image must be a non-empty uint8 (H, W) or (H, W, 3) array, got {img.dtype} {img.shape}")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1] if img.ndim == 3 else img))
    if not ok:  # pragma: no cover - OpenCV always encodes uint8 PNG
        raise ValueError("OpenCV could not encode the image as PNG")
    return buf.tobytes()


def figure_png(fig, dpi: int = 100) -> bytes:
    """PNG of a matplotlib figure (rendered by the Agg canvas, whatever pyplot's backend)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def format_cell(v: Any, digits: int = 3) -> str:
    """Text of one table cell: floats to ``digits`` decimals, None / NaN as an en dash."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "\u2013"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.{digits}f}"
    return str(v)


def _inline(text: str) -> str:
    """Escaped text; `backticks` become <code> (commands and file names in the explanations)."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


@dataclass
class ReportSection:
    """A section of the page: heading, explanation, then its blocks (figures, tables, text) in order."""

    id: str
    title: str
    text: str = ""
    blocks: list[str] = field(default_factory=list)
    _figs: list[str] = field(default_factory=list)  # consecutive figures share one flex row

    def _flush(self) -> None:
        if self._figs:
            self.blocks.append('<div class="figs">' + "".join(self._figs) + "</div>")
            self._figs = []

    def heading(self, text: str, explanation: str = "") -> "ReportSection":
        """A sub-heading (h3) with an optional explanation paragraph under it."""
        self._flush()
        self.blocks.append(f"<h3>{html.escape(text)}</h3>")
        if explanation:
            self.blocks.append(f"<p>{_inline(explanation)}</p>")
        return self

    def paragraph(self, text: str) -> "ReportSection":
        """A paragraph of plain text (escaped)."""
        self._flush()
        self.blocks.append(f"<p>{_inline(text)}</p>")
        return self

    def figure(self, image: Any, caption: str, wide: bool = False) -> "ReportSection":
        """Embed ``image``: PNG bytes, an RGB/grey uint8 array or a matplotlib figure."""
        if isinstance(image, (bytes, bytearray)):
            data = bytes(image)
        elif isinstance(image, np.ndarray):
            data = png_bytes(image)
        elif hasattr(image, "savefig"):
            data = figure_png(image)
        else:
            raise ValueError(f"image must be PNG bytes, an array or a matplotlib figure, got {type(image).__name__}")
        if not data.startswith(b"\x89PNG\r\n\x1a\n"):
            raise ValueError("image: the bytes are not a PNG")
        src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        cls = ' class="wide"' if wide else ""
        self._figs.append(f'<figure{cls}><img src="{src}" alt="{html.escape(caption, quote=True)}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        return self

    def table(self, header: list[str], rows: list[list[Any]], caption: str = "", digits: int = 3,
              table_id: str | None = None) -> "ReportSection":
        """A metric table; numeric cells are right-aligned and carry ``data-value`` (the unrounded number)."""
        self._flush()
        tid = f' id="{html.escape(table_id, quote=True)}"' if table_id else ""
        out = [f"<table{tid}>"]
        if caption:
            out.append(f"<caption>{html.escape(caption)}</caption>")
        out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
        for row in rows:
            if len(row) != len(header):
                raise ValueError(f"table row {row!r} has {len(row)} cells for {len(header)} columns")
            cells = []
            for v in row:
                if _is_num(v) and math.isfinite(float(v)):
                    cells.append(f'<td class="num" data-value="{float(v)!r}">{format_cell(v, digits)}</td>')
                else:
                    cells.append(f"<td>{html.escape(format_cell(v, digits))}</td>")
            out.append("<tr>" + "".join(cells) + "</tr>")
        out.append("</table>")
        self.blocks.append("".join(out))
        return self

    def preformatted(self, text: str) -> "ReportSection":
        """A block of preformatted text (commands, config)."""
        self._flush()
        self.blocks.append(f"<pre>{html.escape(text)}</pre>")
        return self

    def render(self) -> str:
        """The section as HTML (figures still pending in the row are flushed first)."""
        self._flush()
        intro = f"<p>{_inline(self.text)}</p>" if self.text else ""
        return (f'<section id="{html.escape(self.id, quote=True)}"><h2>{html.escape(self.title)}</h2>{intro}'
                + "\n".join(self.blocks) + "</section>")


class HtmlReport:
    """The page: title, lead paragraph, table of contents, sections in the order they were added."""

    def __init__(self, title: str, lead: str = "") -> None:
        self.title, self.lead = title, lead
        self.sections: list[ReportSection] = []

    def section(self, id: str, title: str, text: str = "") -> ReportSection:
        """A new section with this id (unique in the report), title and intro text; returns it to fill."""
        if any(s.id == id for s in self.sections):
            raise ValueError(f"id: a section {id!r} already exists")
        sec = ReportSection(id, title, text)
        self.sections.append(sec)
        return sec

    def render(self) -> str:
        """The whole page: header, table of contents, every section, all images embedded."""
        toc = "".join(f'<li><a href="#{html.escape(s.id, quote=True)}">{html.escape(s.title)}</a></li>'
                      for s in self.sections)
        body = "\n".join(s.render() for s in self.sections)
        lead = f'<p class="lead">{_inline(self.lead)}</p>' if self.lead else ""
        return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
                f'<meta name="viewport" content="width=device-width, initial-scale=1">'
                f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body><main>"
                f"<h1>{html.escape(self.title)}</h1>{lead}<nav><strong>Contents</strong><ol>{toc}</ol></nav>"
                f"\n{body}\n</main></body></html>\n")
