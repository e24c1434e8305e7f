"""Building blocks of a self-contained HTML page: escaping, tables, embedded images, the page.

The page loads nothing: its style is inline, its images are data: URLs, it has no script, and
its Content-Security-Policy forbids anything else, so it opens offline and shows the same
everywhere.
"""

from __future__ import annotations

import base64
import html

#: Nothing but the page's own inline style and data: images (no network, no script).
CONTENT_SECURITY_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0 auto; max-width: 78rem;
       padding: 1rem 1.5rem 3rem; color: #1d1d1f; line-height: 1.4; }
h1 { font-size: 1.6rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.25rem; border-bottom: 1px solid #ddd; padding-bottom: 0.2rem; margin-top: 2.2rem; }
nav a { margin-right: 1rem; }
.status { padding: 0.6rem 0.9rem; border-radius: 4px; background: #e8f4ea; border: 1px solid #9ccaa5; }
.status.partial { background: #fff4e0; border-color: #e0b060; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9rem; color: #444; }
table { border-collapse: collapse; font-size: 0.85rem; margin: 0.6rem 0; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.45rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
thead th { position: sticky; top: 0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.scroll { overflow-x: auto; }
.regime-map td { text-align: center; min-width: 4.5rem; }
.regime-map td.unsettled, tr.unsettled td.settled { font-weight: bold; color: #8a1c1c; }
.regime-map td.not-finished { color: #999; background: #fafafa; }
td.reason { font-size: 0.78rem; max-width: 28rem; }
pre { background: #f7f7f7; border: 1px solid #e3e3e3; padding: 0.8rem; overflow-x: auto; font-size: 0.8rem; }
.note { color: #555; font-size: 0.9rem; }
"""


def escape(text) -> str:
    """`text` (any object, as str) escaped for HTML text and attribute values."""
    return html.escape(str(text), quote=True)


def attributes(attrs: dict | None) -> str:
    """' id="x" class="y"' of {name: value}; None values are left out."""
    return "".join(f' {k}="{escape(v)}"' for k, v in (attrs or {}).items() if v is not None)


def element(tag: str, content: str = "", attrs: dict | None = None) -> str:
    """<tag attrs>content</tag>; `content` is HTML (escape text first)."""
    return f"<{tag}{attributes(attrs)}>{content}</{tag}>"


def cell(text, attrs: dict | None = None, header: bool = False) -> str:
    """A table cell of `text` (escaped)."""
    return element("th" if header else "td", escape(text), attrs)


def table(headers, rows, attrs: dict | None = None) -> str:
    """A table: `headers` (texts, or (text, attrs) pairs; None: no header row) and `rows`, each
    (cells, row attrs) where a cell is a text or a (text, attrs) pair."""

    def cells(items, header=False):
        return "".join(cell(*(c if isinstance(c, tuple) else (c,)), header=header) for c in items)

    head = "" if headers is None else element("thead", element("tr", cells(headers, header=True)))
    body = element("tbody", "".join(element("tr", cells(items), row_attrs) for items, row_attrs in rows))
    return element("div", element("table", head + body, attrs), {"class": "scroll"})


def key_value_table(values: dict, attrs: dict | None = None) -> str:
    """A two-column table of {what: value}, the names as row headers."""
    rows = "".join(element("tr", cell(k, header=True) + cell(v)) for k, v in values.items())
    return element("div", element("table", element("tbody", rows), attrs), {"class": "scroll"})


def png_image(data: bytes, alt: str, attrs: dict | None = None) -> str:
    """<img> of PNG bytes, embedded as a data: URL."""
    source = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    return f'<img src="{source}" alt="{escape(alt)}"{attributes(attrs)}>'


def section(section_id: str, title: str, content: str) -> str:
    return element("section", element("h2", escape(title)) + content, {"id": section_id})


def page(title: str, body: str) -> str:
    """The whole document: UTF-8, the style inline, `body` (HTML) inside."""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{CONTENT_SECURITY_POLICY}\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n")


__all__ = ["CONTENT_SECURITY_POLICY", "attributes", "cell", "element", "escape", "key_value_table", "page",
           "png_image", "section", "table"]
