"""A self-contained HTML page of a Markdown report: every plot and table embedded, every link resolvable.

:func:`write_html_report` renders ``report.md`` of the main job (or any Markdown file) to one HTML file beside
it. The Markdown is the small subset the reports use (headings, paragraphs, lists, tables, code spans and
fences, emphasis, links and images). Links are made to resolve inside the page:

* a link to an image (PNG, JPEG, SVG, GIF) becomes the image itself, embedded as a base64 data URI;
* a link to another Markdown file is rendered once, as an appendix section of the page, and the link points to
  it (``#...``); the linked file's own links are treated the same way, relative to its folder;
* a link to another local file up to :data:`MAX_EMBED_BYTES` becomes a data URI (it opens or downloads from the
  page); a larger one, or one that is missing, is named in plain text with the reason, never as a dead link;
* web links (``http``, ``https``, ``mailto``) and links inside the page are kept.
"""

from __future__ import annotations

import base64
import html
import io
import json
import mimetypes
import re
from pathlib import Path

from doe.files import read_parquet
from studies.response import plot_response

__all__ = ["MAX_EMBED_BYTES", "heading_slug", "markdown_to_html", "write_html_report", "response_section",
           "RESPONSE_FOLDER", "DESIGN_FOLDER", "design_optimization_section"]

#: the job folder's sub-folder that ``tribodyn response --out JOB/response`` writes and :func:`response_section` shows
RESPONSE_FOLDER = "response"
#: the job folder's sub-folder that ``tribodyn design optimize DESIGN --out JOB/design`` writes and the page shows
DESIGN_FOLDER = "design"

MAX_EMBED_BYTES = 2_000_000  #: largest non-image file embedded as a data URI [bytes]
_IMAGES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml",
           ".gif": "image/gif"}
_BULLET = re.compile(r"^\s*[-*]\s+")
_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")
_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}
table{border-collapse:collapse;margin:1em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .5em}
th{background:#f2f2f2}img{max-width:100%;height:auto}code{background:#f5f5f5;padding:0 .2em}
pre{background:#f5f5f5;padding:.6em;overflow-x:auto}section.appendix{border-top:2px solid #888;margin-top:2em}
figure{margin:.6em 0}figcaption{font-size:.85em;color:#555}"""


def heading_slug(text: str) -> str:
    """The anchor of a heading, as GitHub makes it: lower case, punctuation dropped, spaces to hyphens; a link
    ``[..](#slug)`` to a heading of the page resolves in the HTML page as on GitHub."""
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


class _Renderer:
    """Renders Markdown files of one report, collecting the linked Markdown files as appendix sections."""

    def __init__(self, root: Path):
        self.root = root
        self.sections: dict[Path, str] = {}  # resolved path -> anchor id
        self.queue: list[Path] = []
        self.ids: set[str] = set()  # heading ids given so far (unique over the page)

    def anchor(self, path: Path) -> str:
        path = path.resolve()
        if path not in self.sections:
            try:
                name = path.relative_to(self.root.resolve()).as_posix()
            except ValueError:
                name = path.name
            self.sections[path] = "md-" + re.sub(r"[^A-Za-z0-9_-]+", "-", name)
            self.queue.append(path)
        return self.sections[path]

    def link(self, is_image: bool, text: str, target: str, base: Path) -> str:
        label = self.inline_text(text)
        if re.match(r"^(https?:|mailto:|#)", target):
            return f'<a href="{html.escape(target)}">{label}</a>'
        path = (base / target.split("#")[0]).resolve()
        suffix = path.suffix.lower()
        if not path.is_file():
            return f"{label} <em>(file {html.escape(target)} not found)</em>"
        if suffix in _IMAGES:
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            img = f'<img alt="{html.escape(text or path.name)}" src="data:{_IMAGES[suffix]};base64,{data}">'
            return img if is_image else f"<figure>{img}<figcaption>{label}</figcaption></figure>"
        if suffix == ".md":
            return f'<a href="#{self.anchor(path)}">{label}</a>'
        size = path.stat().st_size
        if size > MAX_EMBED_BYTES:
            return f"{label} <em>({html.escape(target)}, {size / 1e6:.1f} MB, not embedded)</em>"
        mime = mimetypes.guess_type(path.name)[0] or "text/plain"
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<a download="{html.escape(path.name)}" href="data:{mime};base64,{data}">{label}</a>'

    @staticmethod
    def inline_text(text: str) -> str:
        out = html.escape(text, quote=False)
        out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
        out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
        return re.sub(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])", r"<em>\1</em>", out)

    def inline(self, text: str, base: Path) -> str:
        parts, last = [], 0
        for m in _LINK.finditer(text):
            parts.append(self.inline_text(text[last:m.start()]))
            parts.append(self.link(m.group(1) == "!", m.group(2), m.group(3), base))
            last = m.end()
        parts.append(self.inline_text(text[last:]))
        return "".join(parts)

    def table(self, rows: list[str], base: Path) -> str:
        cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
        body = [r for r in cells[1:] if not all(re.fullmatch(r":?-+:?", c or "-") for c in r)]
        head = "".join(f"<th>{self.inline(c, base)}</th>" for c in cells[0])
        lines = "".join("<tr>" + "".join(f"<td>{self.inline(c, base)}</td>" for c in r) + "</tr>" for r in body)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{lines}</tbody></table>"

    def heading_id(self, text: str, prefix: str) -> str:
        """A unique id: the heading's slug (:func:`heading_slug`), behind the appendix's anchor in an appendix,
        numbered from -1 when taken (as GitHub does)."""
        slug = prefix + heading_slug(_LINK.sub(r"\2", text).replace("`", ""))
        found, k = slug, 0
        while found in self.ids:
            k += 1
            found = f"{slug}-{k}"
        self.ids.add(found)
        return found

    def render(self, text: str, base: Path, prefix: str = "") -> str:
        out, para, lines = [], [], text.splitlines()
        i = 0

        def flush():
            if para:
                out.append(f"<p>{self.inline(' '.join(para), base)}</p>")
                para.clear()

        while i < len(lines):
            line = lines[i]
            stripped = line.strip()
            if stripped.startswith("```"):
                flush()
                j = i + 1
                while j < len(lines) and not lines[j].strip().startswith("```"):
                    j += 1
                out.append("<pre>" + html.escape("\n".join(lines[i + 1:j])) + "</pre>")
                i = j + 1
                continue
            if stripped.startswith("<!--"):
                while i < len(lines) and "-->" not in lines[i]:
                    i += 1
                i += 1
                continue
            heading = re.match(r"^(#{1,6})\s+(.*)$", stripped)
            if heading:
                flush()
                level = len(heading.group(1))
                out.append(f'<h{level} id="{self.heading_id(heading.group(2), prefix)}">'
                           f"{self.inline(heading.group(2), base)}</h{level}>")
            elif stripped.startswith("|"):
                flush()
                j = i
                while j < len(lines) and lines[j].strip().startswith("|"):
                    j += 1
                out.append(self.table(lines[i:j], base))
                i = j
                continue
            elif re.match(r"^[-*]\s+", stripped):
                flush()
                items = []
                while i < len(lines) and re.match(r"^\s*[-*]\s+", lines[i]):
                    item = _BULLET.sub("", lines[i])
                    items.append(f"<li>{self.inline(item, base)}</li>")
                    i += 1
                out.append("<ul>" + "".join(items) + "</ul>")
                continue
            elif not stripped:
                flush()
            else:
                para.append(stripped)
            i += 1
        flush()
        return "\n".join(out)


def markdown_to_html(path, title: str | None = None) -> str:
    """The self-contained HTML page of a Markdown file and of every Markdown file it links (transitively)."""
    path = Path(path)
    renderer = _Renderer(path.parent)
    renderer.sections[path.resolve()] = "top"
    body = [renderer.render(path.read_text(), path.parent)]
    while renderer.queue:
        sub = renderer.queue.pop(0)
        anchor = renderer.sections[sub]
        rel = renderer.inline_text(sub.name)
        inner = renderer.render(sub.read_text(), sub.parent, anchor + "-")
        body.append(f'<section class="appendix" id="{anchor}"><p><em>{rel}</em> '
                    f'(<a href="#top">back to the top</a>)</p>{inner}</section>')
    section = response_section(path.parent)
    if section:
        body.append(section)
    if (path.parent / DESIGN_FOLDER / "optimize.md").is_file():
        body.append(design_optimization_section(path.parent / DESIGN_FOLDER))
    first = re.search(r"^#\s+(.*)$", path.read_text(), flags=re.MULTILINE)
    name = html.escape(title or (first.group(1) if first else path.stem))
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{name}</title>'
            f"<style>{_STYLE}</style></head><body id=\"top\">\n" + "\n".join(body) + "\n</body></html>\n")


def response_section(job_dir) -> str:
    """The page's frequency-response section, from the response run in ``job_dir/response`` (``tribodyn response
    --out JOB/response``): the dynamic factor per mesh against speed (stable parts of the continuation solid,
    unstable dashed, run-up and run-down markers, unstable orbits as grey x), the jumps and changes of stability
    per curve and the settings; '' when the folder holds no response run.
    """
    folder = Path(job_dir) / RESPONSE_FOLDER
    pq, js = folder / "response.parquet", folder / "response.json"
    if not (pq.is_file() and js.is_file()):
        return ""
    report = json.loads(js.read_text())
    table = read_parquet(pq).to_pandas(use_threads=False)
    st = report["settings"]
    buf = io.BytesIO()
    plot_response(table, report["meshes"], buf, title=f"{st['gearbox']}, {st['torque_nm']:g} N m, "
                                                       f"{st['lubrication']}", per_mesh=True)
    img = base64.b64encode(buf.getvalue()).decode("ascii")
    rows = []
    for label, c in report["curves"].items():
        changes = ", ".join(f"{e['kind']} at {e['speed_rpm']:.0f}" for e in c["stability_changes"]) or "none"
        rows.append(f"<tr><td>{html.escape(label)}</td><td>{c['orbits']}</td>"
                    f"<td>{', '.join(f'{p:.0f}' for p in c['jump_speeds_rpm']) or 'none'}</td>"
                    f"<td>{', '.join(f'{p:.0f}' for p in c['fold_speeds_rpm']) or 'none'}</td>"
                    f"<td>{html.escape(changes)}</td></tr>")
    return (f'<section id="frequency-response"><h2>Frequency response from periodic orbits</h2>'
            f"<p>Dynamic factor K_v = max|F_m| / F_static,m per mesh against sun speed "
            f"({st['speed_from_rpm']:g}-{st['speed_to_rpm']:g} rpm, {st['torque_nm']:g} N m, "
            f"{html.escape(str(st['lubrication']))}; gearbox hash <code>{html.escape(str(st['gearbox_hash']))}"
            f"</code>; {html.escape(st['method'])}). From <code>{html.escape(RESPONSE_FOLDER)}/response.json"
            f"</code>.</p><figure><img alt=\"frequency response\" src=\"data:image/png;base64,{img}\">"
            f"<figcaption>continuation solid where stable, dashed where unstable; run-up ^, run-down v; grey x: "
            f"an unstable orbit where the march found another attractor; arrows: jumps</figcaption></figure>"
            f"<table><thead><tr><th>curve</th><th>orbits</th><th>jumps [rpm]</th><th>folds [rpm]</th>"
            f"<th>changes of stability [rpm]</th></tr></thead><tbody>{''.join(rows)}</tbody></table></section>")


def write_html_report(md_path, out_path=None) -> Path:
    """Write the self-contained HTML page of ``md_path`` (default: beside it, ``.html``); return its path."""
    md_path = Path(md_path)
    if not md_path.is_file():
        raise ValueError(f"md_path must be an existing Markdown file, {str(md_path)!r} is not")
    out = Path(out_path) if out_path is not None else md_path.with_suffix(".html")
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(markdown_to_html(md_path))
    tmp.replace(out)
    return out


def design_optimization_section(folder) -> str:
    """One self-contained HTML ``<section>`` of a design optimisation (``design optimize``'s ``optimize.md`` in
    ``folder``): baseline against the verified optimum, the history plot and table, the response surface, the
    images embedded; for a report page that gathers several studies."""
    path = Path(folder) / "optimize.md"
    if not path.is_file():
        raise ValueError(f"folder must hold a design optimisation's optimize.md, {str(path)!r} does not exist")
    renderer = _Renderer(path.parent)
    renderer.sections[path.resolve()] = "design-optimization"
    body = renderer.render(path.read_text(), path.parent, "design-optimization-")
    return f'<section class="design-optimization" id="design-optimization">{body}</section>'
