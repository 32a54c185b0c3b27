"""Pages from report blocks: (kind, payload) with kind h1, h2, p, table (caption, header,
rows) or img (file name, caption), as Markdown or as self-contained HTML."""

from __future__ import annotations

import html


def markdown_page(blocks) -> str:
    out = []
    for kind, p in blocks:
        if kind == "h1":
            out.append(f"# {p}\n")
        elif kind == "h2":
            out.append(f"## {p}\n")
        elif kind == "p":
            out.append(f"{p}\n")
        elif kind == "table":
            cap, head, rows = p
            out.append(f"*{cap}*\n")
            out.append("| " + " | ".join(map(str, head)) + " |")
            out.append("|" + "---|" * len(head))
            out += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
            out.append("")
        elif kind == "img":
            name, cap = p
            out.append(f"![{cap}]({name})\n\n*{cap}*\n")
    return "\n".join(out)


def html_page(blocks) -> str:
    e = html.escape
    out = [
        "<!doctype html><html><head><meta charset='utf-8'><title>bayeswl report</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #bbb;"
        "padding:2px 6px;font-size:13px}img{max-width:100%}</style></head><body>",
    ]
    for kind, p in blocks:
        if kind in ("h1", "h2"):
            out.append(f"<{kind}>{e(p)}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{e(p)}</p>")
        elif kind == "table":
            cap, head, rows = p
            out.append(
                f"<table><caption>{e(cap)}</caption><tr>"
                + "".join(f"<th>{e(str(h))}</th>" for h in head)
                + "</tr>"
            )
            out += ["<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in rows]
            out.append("</table>")
        elif kind == "img":
            name, cap = p
            out.append(
                f"<figure><img src='{e(name)}' alt='{e(cap)}'>"
                f"<figcaption>{e(cap)}</figcaption></figure>"
            )
    out.append("</body></html>")
    return "\n".join(out)
