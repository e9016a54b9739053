"""Self-contained HTML rendering of a report's typed data (:mod:`cranksynth.report.data`).

Every number on the page is a leaf of the typed data (read from ``data.json``)
and wrapped as ``<span data-key="a.b.0.c" data-fmt=".6g">`` with the leaf's key,
so a reader (or a test) can check it against the JSON: the text is
``format(value, fmt)`` of the value at that key.  Special formats:
``data-fmt="str"`` (the text is the value), ``"bool:YES|NO"`` and
``"none"`` (the value is null, shown as a dash).  Nothing is computed here.
"""

from __future__ import annotations

import base64
import html

from cranksynth.report.data import Flag, Num, Raw, Text

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,Helvetica,Arial,sans-serif;color:#1d2329;
 margin:0;background:#f6f7f9;line-height:1.45}
main{max-width:1080px;margin:0 auto;padding:24px 28px 60px;background:#fff;box-shadow:0 0 12px #0001}
h1{font-size:1.55em;margin:.2em 0 .3em}
h2{font-size:1.22em;margin:1.8em 0 .5em;border-bottom:2px solid #e3e7ec;padding-bottom:.2em}
h3{font-size:1.02em;margin:1.2em 0 .4em}
p.lead{color:#4b5560;margin-top:0}
table{border-collapse:collapse;margin:.4em 0 1em;font-size:.88em}
th,td{border:1px solid #dde2e8;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f0f3f6;font-weight:600} td.r,th.r{text-align:right;font-variant-numeric:tabular-nums}
.grid2{display:flex;gap:28px;flex-wrap:wrap} .grid2>div{flex:1 1 420px}
figure{margin:1em 0 1.6em} figure img{max-width:100%;height:auto;border:1px solid #e3e7ec}
figcaption{font-size:.88em;color:#3d4650;margin-top:.3em} figcaption b{color:#1d2329}
.note{background:#fff7e0;border-left:4px solid #e0a800;padding:6px 10px;margin:.6em 0;font-size:.9em}
.info{background:#eef6ee;border-left:4px solid #3a8a3a;padding:6px 10px;margin:.6em 0;font-size:.9em}
.fail{background:#fdecec;border-left:4px solid #c62828;padding:6px 10px;margin:.6em 0;font-size:.9em}
.ok{color:#1b7f3b;font-weight:600} .bad{color:#c62828;font-weight:600} .warn{color:#a05a00;font-weight:600}
p.verdict{font-size:1.05em;background:#f3f8fd;border:1px solid #d6e6f5;padding:10px 14px;border-radius:4px}
p.verdict span.ok,p.verdict span.bad,p.verdict span.warn{padding:1px 8px;border-radius:3px;color:#fff;
 text-transform:uppercase}
p.verdict span.ok{background:#1b7f3b} p.verdict span.bad{background:#c62828}
p.verdict span.warn{background:#b26a00}
ul.bad li,ul.warn li{font-weight:500} p.small{font-size:.85em;color:#4b5560}
.summary{background:#f3f8fd;border:1px solid #d6e6f5;padding:8px 14px;border-radius:4px}
.summary li{margin:.15em 0}
nav{font-size:.88em;margin:.6em 0 1em} nav a{margin-right:12px;color:#1565c0;text-decoration:none}
code,.mono{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:.92em}
details{margin:.4em 0 1em} summary{cursor:pointer;color:#1565c0}
.claim{font-size:.88em;background:#f7f7f7;padding:6px 10px;border:1px solid #e6e6e6}
footer{font-size:.8em;color:#6b7580;margin-top:3em}
"""

# Sets data-images-loaded on <body> once every image reports complete with a
# non-zero natural width (a headless browser's dumped DOM shows it).
_SCRIPT = """
function csCheckImages(){var im=document.images,ok=true,n=0;
for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0){n++;}else{ok=false;}}
document.body.setAttribute('data-images-loaded',ok?'all':'missing');
document.body.setAttribute('data-images-ok',String(n));}
window.addEventListener('load',csCheckImages);
"""


class MissingKey(KeyError):
    """A template asked for a key the data dict does not have."""


def lookup(data, key: str):
    """The value at a dotted key ("a.b.0.c"; integers index lists)."""
    cur = data
    for part in key.split("."):
        if isinstance(cur, list):
            try:
                cur = cur[int(part)]
            except (ValueError, IndexError):
                raise MissingKey(key) from None
        elif isinstance(cur, dict):
            if part not in cur:
                raise MissingKey(key)
            cur = cur[part]
        else:
            raise MissingKey(key)
    return cur


def has_key(data, key: str) -> bool:
    """Whether ``data`` has the dotted key."""
    try:
        lookup(data, key)
    except MissingKey:
        return False
    return True


class Renderer:
    """Renders values of a data dict by dotted key (the tolerance study's page, whose data has no
    schema); a study's page renders its typed data with :func:`num`, :func:`text`, :func:`flag`."""

    def __init__(self, data: dict) -> None:
        self.data = data

    def get(self, key: str, default=None):
        try:
            return lookup(self.data, key)
        except MissingKey:
            return default

    def has(self, key: str) -> bool:
        return has_key(self.data, key) and lookup(self.data, key) is not None

    def num(self, key: str, fmt: str = ".6g", unit: str = "") -> str:
        """A number: ``<span data-key data-fmt>format(value, fmt)</span> unit``."""
        v = lookup(self.data, key)
        if v is None:
            return f'<span class="n" data-key="{key}" data-fmt="none">&ndash;</span>'
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"{key}: not a number ({v!r})")
        text = format(v, fmt)
        u = f"&nbsp;{unit}" if unit else ""
        return f'<span class="n" data-key="{key}" data-fmt="{fmt}">{text}</span>{u}'

    def text(self, key: str) -> str:
        v = lookup(self.data, key)
        if v is None:
            return f'<span data-key="{key}" data-fmt="none">&ndash;</span>'
        return f'<span data-key="{key}" data-fmt="str">{html.escape(str(v))}</span>'

    def flag(self, key: str, yes: str = "yes", no: str = "no", good: bool | None = True) -> str:
        v = bool(lookup(self.data, key))
        cls = "" if good is None else (' class="ok"' if v == good else ' class="bad"')
        return f'<span{cls} data-key="{key}" data-fmt="bool:{yes}|{no}">{yes if v else no}</span>'


def _absent(what: str) -> KeyError:
    return MissingKey(f"{what}: the field is not in data.json (check it is there before showing it)")


def num(x: Num | None, fmt: str = ".6g", unit: str = "") -> str:
    """A number: ``<span data-key data-fmt>format(value, fmt)</span> unit`` (a dash for null)."""
    if x is None:
        raise _absent("num")
    v, key = x.value, x.key
    if v is None:
        return f'<span class="n" data-key="{key}" data-fmt="none">&ndash;</span>'
    text_ = format(v, fmt)
    u = f"&nbsp;{unit}" if unit else ""
    return f'<span class="n" data-key="{key}" data-fmt="{fmt}">{text_}</span>{u}'


def text(x: Text | Raw | None) -> str:
    """A string (a dash for null)."""
    if x is None:
        raise _absent("text")
    if x.value is None:
        return f'<span data-key="{x.key}" data-fmt="none">&ndash;</span>'
    return f'<span data-key="{x.key}" data-fmt="str">{html.escape(str(x.value))}</span>'


def flag(x: Flag | Raw | None, yes: str = "yes", no: str = "no", good: bool | None = True) -> str:
    """A boolean as ``yes`` or ``no``, marked good or bad by whether it is ``good`` (None: unmarked)."""
    if x is None:
        raise _absent("flag")
    v = bool(x.value)
    cls = "" if good is None else (' class="ok"' if v == good else ' class="bad"')
    return f'<span{cls} data-key="{x.key}" data-fmt="bool:{yes}|{no}">{yes if v else no}</span>'


def has(x) -> bool:
    """Whether data.json has the value and it is not null (a leaf), or has the object (a schema)."""
    if x is None:
        return False
    return x.value is not None if isinstance(x, (Num, Text, Flag, Raw)) else True


def val(x, default=None):
    """The value of a leaf, or ``default`` where data.json lacks the field (not where it is null)."""
    return default if x is None else x.value


def esc(s: str) -> str:
    return html.escape(str(s))


def table(head: list[str], rows: list[list[str]], right: set[int] | None = None) -> str:
    """An HTML table; cells are HTML already (use spans for numbers)."""
    right = right or set()
    th = "".join(f'<th{" class=r" if i in right else ""}>{h}</th>' for i, h in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td{" class=r" if i in right else ""}>{c}</td>'
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def figure(name: str, png: bytes, caption: str, alt: str) -> str:
    uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return (f'<figure id="fig-{name}"><img src="{uri}" alt="{esc(alt)}" data-file="fig_{name}.png">'
            f"<figcaption>{caption}</figcaption></figure>")


def page(title: str, heading: str, body: str, nav: list[tuple[str, str]]) -> str:
    links = "".join(f'<a href="#{a}">{esc(t)}</a>' for a, t in nav)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{_CSS}</style><script>{_SCRIPT}</script></head>"
            f"<body><main><h1>{heading}</h1><nav>{links}</nav>{body}"
            "<footer>Written by cranksynth. Every number on this page is read from data.json "
            "(each is a <code>span</code> with its <code>data-key</code>); the figures are embedded "
            "and also written as PNG files beside this page.</footer></main></body></html>\n")
