"""``RUN/report.html``: one self-contained page per run folder with the run summary, every
figure and the movie, all linked by relative paths (the folder can be moved or served as is).
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

from tisph.services.io.atomic import write_text

FIRST_FIGURES = ("figure6.png", "final.png")  # shown first, in this order
SUMMARY_ROWS = (("scene", "scene"), ("complete", "complete"), ("particles", "particles"),
                ("steps", "steps"), ("sim_time", "sim time"), ("t_end", "t_end"),
                ("wall_seconds", "wall seconds"),
                ("particle_steps_per_second", "particle-steps/s"), ("arch", "arch"),
                ("arch_actual", "arch (actual)"), ("precision", "precision"),
                ("threads", "threads"), ("version", "tisph version"))

CSS = """body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;
padding:3px 10px;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1em 0}img,video{max-width:100%;height:auto;border:1px solid #ddd}
.thumbs img{width:220px;margin:2px}figcaption{color:#555;font-size:0.9em}"""


def _fmt(v) -> str:
    """A table cell: numbers with up to 6 significant digits, others as text."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, int):
        return f"{v:,}" if abs(v) >= 10000 else str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
            return f"{v:.4e}"
        return f"{v:.6g}"
    return str(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _row(key: str, value) -> str:
    cls = ' class="num"' if _is_number(value) else ""
    return f"<tr><th>{html.escape(key)}</th><td{cls}>{html.escape(_fmt(value))}</td></tr>"


def figures(run_dir: Path) -> list[str]:
    """Top-level PNGs of the run folder, figure6.png and final.png first, then by name."""
    pngs = sorted(p.name for p in run_dir.glob("*.png") if p.is_file())
    first = [f for f in FIRST_FIGURES if f in pngs]
    return first + [p for p in pngs if p not in first]


def _src(rel: str) -> str:
    """An attribute-safe relative URL for a file name inside the run folder."""
    from urllib.parse import quote

    return html.escape(quote(rel), quote=True)


def report_html(run_dir, summary: dict) -> str:
    """The report page of ``run_dir`` for ``summary`` (see :func:`write_report`)."""
    run_dir = Path(run_dir)
    title = f"tisph run: {summary.get('scene', run_dir.name)}"
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{CSS}</style>", "</head>",
             "<body>", f"<h1>{html.escape(title)}</h1>",
             f"<p>Run folder <code>{html.escape(run_dir.name)}</code></p>",
             "<h2>Summary</h2>", "<table>"]
    for key, name in SUMMARY_ROWS:
        if key in summary:
            parts.append(_row(name, summary[key]))
    parts.append("</table>")
    metrics = {k: v for k, v in (summary.get("metrics") or {}).items() if _is_number(v)}
    if metrics:
        docs = summary.get("metrics_doc") or {}
        parts += ["<h2>Metrics</h2>", "<table>",
                  "<tr><th>metric</th><th>value</th><th>meaning</th></tr>"]
        unsteady = not_stationary(summary.get("metrics") or {})
        for k, v in metrics.items():
            note = (" <strong>Not stationary over its averaging window: no result yet."
                    "</strong>" if k in unsteady else "")
            parts.append(f"<tr><th>{html.escape(str(k))}</th><td class=\"num\">"
                         f"{html.escape(_fmt(v))}</td><td>{html.escape(str(docs.get(k, '')))}"
                         f"{note}</td></tr>")
        parts.append("</table>")
    params = summary.get("params")
    if isinstance(params, dict) and params:
        parts += ["<details>", "<summary>Parameters</summary>", "<table>"]
        parts += [_row(str(k), v) for k, v in params.items()]
        parts += ["</table>", "</details>"]
    render = run_dir / "render.json"
    if render.is_file():
        try:
            r = json.loads(render.read_text())
        except ValueError:
            r = None
        if isinstance(r, dict):
            parts += ["<h2>Rendering</h2>", "<table>"]
            for k in ("field", "renders", "movie_frames", "ms_per_render", "render_seconds",
                      "write_seconds", "disabled"):
                if k in r:
                    parts.append(_row(k, r[k]))
            parts.append("</table>")
    if (run_dir / "movie.mp4").is_file():
        parts += ["<h2>Movie</h2>", '<video controls preload="metadata" '
                  f'src="{_src("movie.mp4")}">',
                  f'<a href="{_src("movie.mp4")}">movie.mp4</a>', "</video>"]
    figs = figures(run_dir)
    if figs:
        parts.append("<h2>Figures</h2>")
        for f in figs:
            parts += ["<figure>", f'<a href="{_src(f)}"><img src="{_src(f)}" '
                      f'alt="{html.escape(f, quote=True)}"></a>',
                      f"<figcaption>{html.escape(f)}</figcaption>", "</figure>"]
    frames = sorted(p.name for p in (run_dir / "frames").glob("*.png")) \
        if (run_dir / "frames").is_dir() else []
    if frames:
        parts += ["<h2>Frames</h2>", '<div class="thumbs">']
        for f in frames:
            rel = f"frames/{f}"
            parts.append(f'<a href="{_src(rel)}"><img src="{_src(rel)}" '
                         f'alt="{html.escape(f, quote=True)}"></a>')
        parts.append("</div>")
    links = [f for f in ("summary.json", "scene.json", "snapshots.xdmf")
             if (run_dir / f).is_file()]
    if links:
        parts += ["<h2>Files</h2>", "<ul>"]
        parts += [f'<li><a href="{_src(f)}">{html.escape(f)}</a></li>' for f in links]
        parts.append("</ul>")
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def write_report(run_dir, summary: dict | None = None) -> Path:
    """Write ``RUN/report.html`` (summary table, numeric metrics, rendering cost, the movie,
    every top-level PNG, the PNG frames) atomically; ``summary`` defaults to summary.json."""
    run_dir = Path(run_dir)
    if summary is None:
        from tisph.services.io.jsonfile import load_json

        summary = load_json(run_dir / "summary.json")
    path = run_dir / "report.html"
    write_text(path, report_html(run_dir, summary))
    return path


def not_stationary(metrics: dict) -> list[str]:
    """The metrics a scene marks as not stationary over their averaging window (a metric X
    with ``X_stationary`` false, ``services/analysis/stats.stationarity``)."""
    return [k[: -len("_stationary")] for k, v in metrics.items()
            if k.endswith("_stationary") and v is False]
