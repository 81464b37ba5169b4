"""``nocgym leaderboard``: records -> ``README.md``, ``index.html`` and PNG figures.

Everything is generated from the records files (``*.jsonl``) and the training curves,
so the published leaderboard is reproducible from what is committed with one command.
``index.html`` is one static page (inline CSS and script, figures beside it) whose tables
sort by any column on a click; ``index.html#sort=TABLE,COLUMN,asc|desc`` opens it sorted.
"""

from __future__ import annotations

import html
import json
import math
import re
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from nocgym.bench.envdocs import videos_of, write_env_pages
from nocgym.bench.figures import learning_curves, score_vs_compute
from nocgym.bench.gap import gap_table
from nocgym.bench.metrics import CONFIDENCE, Estimate, Row, aggregate, overall
from nocgym.bench.records import read_records
from nocgym.bench.suite import record_key
from nocgym.io import write_text_atomic

TITLE = "nocgym leaderboard"
GAP_TEXT = (
    "Success rate of each policy as the simulated hardware gets real: `ideal` is the "
    "off-the-shelf simulator (no actuator dynamics, delays or sensor effects), `nominal` "
    "the robot's published hardware, `harsh` its worst case. A policy that holds only "
    "in `ideal` would not hold on the robot (thesis Paper VI). Brackets: bootstrap "
    "interval over seeds; parentheses: episodes."
)


def _ci(e: Estimate | None, scale: float = 1.0, fmt: str = ".3g") -> str:
    if e is None or e.n == 0 or not math.isfinite(e.value):
        return "-"
    v, lo, hi = (format(x * scale + 0.0, fmt) for x in (e.value, e.low, e.high))
    return v if lo == hi else f"{v} [{lo}, {hi}]"


def _num(x: float | None, fmt: str = ".3g") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _sort_rows(rows: Iterable[Row]) -> list[Row]:
    return sorted(
        rows,
        key=lambda r: (
            r.profile != "nominal",
            r.profile,
            -r.success.value,
            -(r.ret.value if math.isfinite(r.ret.value) else -1e300),
        ),
    )


def _policy_note(row: Row, reference: Row | None) -> str:
    """What a reader must know about a row: the RL budget, and whether it was enough."""
    ident = row.identity
    parts = []
    if ident.get("kind") == "sb3":
        steps, secs = ident.get("trained_steps"), ident.get("trained_seconds")
        if steps is not None:
            parts.append(f"{ident.get('algo', '').upper()} trained {steps:,} steps in {secs:.0f} s")
        if reference is not None and row.success.value < reference.success.value:
            parts.append("budget not enough: below the reference controller")
    solver = row.solver
    if solver.get("solve_median_s") is not None:
        parts.append(
            f"{solver.get('method') or 'solver'}: solve median "
            f"{1e3 * solver['solve_median_s']:.2f} ms, p95 {1e3 * (solver['solve_p95_s'] or 0):.2f}"
            f" ms, {solver['failures']} failed solves"
        )
    if solver.get("mode") == "asynchronous" and solver.get("plan_delay_median_s") is not None:
        worst = 1e3 * (solver["plan_delay_max_s"] or 0.0)
        parts.append(
            f"asynchronous: plans in effect {1e3 * solver['plan_delay_median_s']:.2f} ms after "
            f"their start (median of episode means), at most {worst:.1f} ms"
        )
    if ident.get("estimator"):
        parts.append(f"estimator {ident['estimator']}")
    if row.errors:
        parts.append(f"{row.errors} episode(s) raised")
    return "; ".join(parts)


# Columns of a per-env table: header, cell text, sort value.
def _env_columns(row: Row, reference: Row | None) -> list[tuple[str, str, Any]]:
    err = row.task_error_name or "task error"
    return [
        ("policy", row.policy, row.policy),
        ("profile", row.profile, row.profile),
        ("latency", row.latency, row.latency),
        (f"success [{CONFIDENCE:.0%} CI]", _ci(row.success, 100, ".0f") + " %", row.success.value),
        ("return [CI]", _ci(row.ret), row.ret.value),
        ("IQM return", _ci(row.ret_iqm), row.ret_iqm.value),
        (
            "normalized",
            _ci(row.normalized, fmt=".2f"),
            row.normalized.value if row.normalized else None,
        ),
        (err, _ci(row.task_error), row.task_error.value if row.task_error else None),
        (
            "act() p50 / p95 / mean [us]",
            f"{_num(row.compute_p50_us, '.1f')} / {_num(row.compute_p95_us, '.1f')} / "
            f"{_num(row.compute_mean_us, '.1f')}",
            row.compute_p50_us,
        ),
        ("lag [ms]", _num(row.lag_ms), row.lag_ms),
        ("seeds x episodes", f"{row.seeds} x {row.episodes // max(row.seeds, 1)}", row.episodes),
        (
            "failures",
            ", ".join(f"{k or 'none'}: {v}" for k, v in sorted(row.failures.items())) or "-",
            sum(row.failures.values()),
        ),
        ("notes", _policy_note(row, reference), ""),
    ]


def _overall_columns(o: dict[str, Any]) -> list[tuple[str, str, Any]]:
    n, c = o["normalized_iqm"], o["normalized_iqm_common"]
    return [
        ("profile", o["profile"], o["profile"]),
        ("policy", o["policy"], o["policy"]),
        ("latency", o["latency"], o["latency"]),
        ("envs", str(o["envs"]), o["envs"]),
        ("mean success (its envs)", f"{100 * o['success_mean']:.0f} %", o["success_mean"]),
        (
            "IQM normalized, common envs [CI]",
            _ci(c, fmt=".2f"),
            c.value if c else None,
        ),
        ("IQM normalized, its envs [CI]", _ci(n, fmt=".2f"), n.value if n else None),
    ]


def _reference_of(rows: list[Row]) -> dict[tuple[str, str], Row]:
    return {
        (r.env_id, r.profile): r for r in rows if r.policy == "reference" and r.latency == "none"
    }


def _versions(records: list[dict[str, Any]]) -> dict[str, list[str]]:
    seen: dict[str, set] = defaultdict(set)
    for r in records:
        for k, v in r.get("versions", {}).items():
            seen[k].add(str(v))
    return {k: sorted(v) for k, v in sorted(seen.items())}


def _hardware(records: list[dict[str, Any]]) -> list[tuple[str, str, str, str]]:
    seen = set()
    for r in records:
        h = r.get("hardware")
        if h:
            seen.add((r["env_id"], h["profile"], h["sha256"], h.get("description", "")))
    return sorted(seen)


def _unique(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per episode: two suites that share rows (say, the reference controller
    without lag) ran the same deterministic episode; the first file's record counts."""
    seen, out = set(), []
    for r in records:
        key = record_key(r)
        if key not in seen:
            seen.add(key)
            out.append(r)
    return out


def _rankings(summary: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """Per profile, the policies from best to worst IQM normalized score on common envs."""
    by_profile: dict[str, list[tuple[float, str]]] = defaultdict(list)
    common: dict[str, list[str]] = {}
    for o in summary:
        n = o["normalized_iqm_common"]
        common[o["profile"]] = o["common_envs"]
        if n is not None and math.isfinite(n.value):
            label = o["policy"] if o["latency"] == "none" else f"{o['policy']} ({o['latency']})"
            by_profile[o["profile"]].append((n.value, label))
    return [
        (
            profile,
            " > ".join(f"{label} ({value:.2f})" for value, label in sorted(v, reverse=True))
            + f", on {', '.join(e.split('/')[-1] for e in common[profile])}",
        )
        for profile, v in sorted(by_profile.items())
    ]


def _absent(rows: list[Row]) -> dict[str, dict[str, str]]:
    """Per env, the policies that have rows on other envs but not on this one (by name: a
    row with env options, ``mpc [action_mode=pd_ff]``, is policy ``mpc`` there)."""
    name = lambda r: r.identity.get("name") or r.policy  # noqa: E731
    kinds = {name(r): r.identity.get("kind", "") for r in rows}
    present: dict[str, set[str]] = defaultdict(set)
    for r in rows:
        present[r.env_id].add(name(r))
    return {
        env: {p: kinds[p] for p in sorted(set(kinds) - names)}
        for env, names in present.items()
        if set(kinds) - names
    }


def _absent_note(absent: dict[str, str]) -> str:
    return (
        "No records on this env: "
        + "; ".join(
            name + (" (no trained policy file for it)" if kind == "sb3" else "")
            for name, kind in absent.items()
        )
        + "."
    )


def _md_table(header: list[str], body: list[list[str]]) -> list[str]:
    def clean(s: str) -> str:
        return s.replace("|", "\\|")

    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(clean(c) for c in row) + " |" for row in body),
    ]


def write_leaderboard(
    records_dir: str | Path = "leaderboards/records",
    out: str | Path = "leaderboards",
    curves: str | Path | None = "leaderboards/training",
    notes: str | Path | None = None,
) -> list[Path]:
    """Generates the leaderboard in ``out`` from every ``*.jsonl`` in ``records_dir``.

    ``notes`` (a Markdown file, default ``out/NOTES.md`` if present) is included as the
    section "Notes". Returns the files written. Raises ``ValueError`` without records.
    """
    records_dir, out = Path(records_dir), Path(out)
    files = sorted(records_dir.glob("*.jsonl"))
    records = _unique([r for f in files for r in read_records(f)])
    if not records:
        raise ValueError(f"no records in {records_dir}/*.jsonl; run `nocgym bench` first")
    rows = aggregate(records)
    summary = overall(rows)
    refs = _reference_of(rows)
    written: list[Path] = []
    by_env: dict[str, list[Row]] = defaultdict(list)
    for row in rows:
        by_env[row.env_id].append(row)
    figures = {}
    for env_id, env_rows in sorted(by_env.items()):
        name = env_id.split("/")[-1]
        figures[env_id] = score_vs_compute(env_id, env_rows, out / "figures" / f"{name}.png")
        written.append(figures[env_id])
    curve_png = (
        learning_curves(Path(curves), out / "figures" / "learning_curves.png")
        if (curves and Path(curves).is_dir())
        else None
    )
    if curve_png:
        written.append(curve_png)
    pages = write_env_pages(out / "envs")
    written += pages.values()
    notes_path = Path(notes) if notes else out / "NOTES.md"
    notes_text = notes_path.read_text().strip() if notes_path.is_file() else ""
    context = {
        "files": [(str(f), len(read_records(f))) for f in files],
        "episodes": len(records),
        "versions": _versions(records),
        "hardware": _hardware(records),
        "suites": sorted({r["suite"] for r in records}),
        "absent": _absent(rows),
        "pages": pages,
        "rel": lambda p: p.relative_to(out).as_posix(),
        "videos": {env_id: videos_of(env_id, out) for env_id in by_env},
    }
    written.append(
        write_text_atomic(
            out / "README.md",
            _markdown(rows, summary, refs, by_env, figures, curve_png, notes_text, context),
        )
    )
    written.append(
        write_text_atomic(
            out / "index.html",
            _html(rows, summary, refs, by_env, figures, curve_png, notes_text, context),
        )
    )
    return written


def _markdown(rows, summary, refs, by_env, figures, curve_png, notes, ctx) -> str:
    lines = [
        f"# {TITLE}",
        "",
        "Generated by `nocgym leaderboard` from the episode records in "
        + ", ".join(f"`{f}` ({n} episodes)" for f, n in ctx["files"])
        + "; do not edit by hand. Also as a sortable page: [index.html](index.html).",
        "",
        "Every statistic is over seeds (each seed's episodes averaged first), with "
        f"{CONFIDENCE:.0%} bootstrap confidence intervals in brackets. *Normalized* is the "
        "return rescaled per env and profile so that the zero policy scores 0 and the "
        "reference controller 1; the overall score is its interquartile mean (IQM) over "
        "every (env, seed). `act()` times are the policy's measured compute time per "
        "control step on the machine that ran the episodes; *lag* is the command delay "
        'that compute time caused in `latency = "measured"` rows.',
        "",
        "## Overall",
        "",
    ]
    header = [c[0] for c in _overall_columns(summary[0])] if summary else []
    lines += _md_table(header, [[c[1] for c in _overall_columns(o)] for o in summary])
    rankings = _rankings(summary)
    if rankings:
        lines += ["", "Ranking by IQM normalized score on the envs every policy ran on:", ""]
        lines += [f"- `{profile}`: {order}" for profile, order in rankings]
    gap = gap_table(rows)
    if gap:
        lines += ["", "## Hardware gap", "", GAP_TEXT, ""]
        lines += _md_table(*gap)
    if notes:
        lines += ["", "## Notes", "", notes]
    for env_id, env_rows in sorted(by_env.items()):
        ordered = _sort_rows(env_rows)
        lines += ["", f"## {env_id}", ""]
        videos = ctx["videos"].get(env_id, {})
        if videos:
            lines += [" ".join(f"![{p}]({v.as_posix()})" for p, v in videos.items()), ""]
        lines += [f"![score vs compute]({ctx['rel'](figures[env_id])})", ""]
        if env_id in ctx["pages"]:
            lines += [
                f"Task, observation and action layout: [{env_id.split('/')[-1]}]"
                f"({ctx['rel'](ctx['pages'][env_id])}).",
                "",
            ]
        if ctx["absent"].get(env_id):
            lines += [_absent_note(ctx["absent"][env_id]), ""]
        cols = [_env_columns(r, refs.get((r.env_id, r.profile))) for r in ordered]
        lines += _md_table([c[0] for c in cols[0]], [[c[1] for c in row] for row in cols])
    if curve_png:
        lines += [
            "",
            "## Training curves",
            "",
            "Deterministic evaluation return of the SB3 baselines during training "
            "(mean +- std over the evaluation episodes); budgets in the notes column "
            "and in each policy's `.json` sidecar.",
            "",
            f"![learning curves]({ctx['rel'](curve_png)})",
        ]
    lines += [
        "",
        "## Versions and hardware",
        "",
        "Versions seen in the records: "
        + "; ".join(f"{k} {', '.join(v)}" for k, v in ctx["versions"].items())
        + ".",
        "",
    ]
    lines += _md_table(
        ["env", "profile", "hardware digest", "description"], [list(h) for h in ctx["hardware"]]
    )
    return "\n".join(lines) + "\n"


_CODE = re.compile(r"(`+)(.+?)\1", re.S)
_LINK = re.compile(r"\[([^\]]+)\]\(([^()\s]+)\)")
_STRONG = re.compile(r"(\*\*|__)(?=\S)(.+?)(?<=\S)\1", re.S)
_EM = re.compile(  # *a* also inside a word (2*3*4), _a_ only around words (snake_case)
    r"(?<!\*)\*(?=[^\s*])(.+?)(?<=[^\s*])\*(?!\*)|(?<![_\w])_(?=[^\s_])(.+?)(?<=[^\s_])_(?![_\w])",
    re.S,
)


def _safe_url(url: str) -> bool:
    """A web or mail address, or a relative one: not ``javascript:`` and the like."""
    if url.lower().startswith(("http://", "https://", "mailto:")):
        return True
    return ":" not in re.split(r"[/?#]", url, maxsplit=1)[0]


def _inline(text: str) -> str:
    """Markdown inline text as HTML: `code`, [links](url), **strong**, *emphasis*.

    Everything else is escaped. Code spans and link targets are set aside first, so that
    what they hold is never read as emphasis; a link whose target is not a web, mail or
    relative address (``javascript:``) is shown as its text only.
    """
    kept: list[str] = []

    def keep(markup: str) -> str:
        kept.append(markup)
        return f"\x00{len(kept) - 1}\x00"

    def link(m: re.Match) -> str:
        label, url = m.group(1), m.group(2)
        if not _safe_url(url):
            return label
        return keep(f"<a href=\"{html.escape(url, quote=True)}\">") + label + keep("</a>")

    text = text.replace("\x00", "")
    text = _CODE.sub(lambda m: keep(f"<code>{html.escape(m.group(2).strip())}</code>"), text)
    text = html.escape(_LINK.sub(link, text), quote=False)
    text = _STRONG.sub(r"<strong>\2</strong>", text)
    text = _EM.sub(lambda m: f"<em>{m.group(1) or m.group(2)}</em>", text)
    return re.sub("\x00(\\d+)\x00", lambda m: kept[int(m.group(1))], text)


_ITEM = re.compile(r"( *)([-*+]|\d+[.)]) +(.*)")


def _notes_html(notes: str) -> str:
    """The notes' Markdown as HTML: paragraphs, ``#`` headings, bullet and numbered lists
    (an item goes on over its indented lines), and the inline markup of ``_inline``."""
    out = []
    blocks = []
    for block in re.split(r"\n\s*\n", notes.strip()):
        lines = block.splitlines()
        start = next((i for i, x in enumerate(lines) if i and _ITEM.fullmatch(x)), None)
        if start is not None and not _ITEM.fullmatch(lines[0]):  # a list right after text
            blocks += [lines[:start], lines[start:]]
        else:
            blocks.append(lines)
    for lines in blocks:
        if not lines:
            continue
        heading = re.fullmatch(r"(#{1,4}) +(.*?)#*", lines[0].strip())
        if heading and len(lines) == 1:
            level = min(len(heading.group(1)) + 2, 6)  # under the page's own h2 "Notes"
            out.append(f"<h{level}>{_inline(heading.group(2).strip())}</h{level}>")
            continue
        first = _ITEM.fullmatch(lines[0])
        if first:
            tag = "ol" if first.group(2)[0].isdigit() else "ul"
            items: list[list[str]] = []
            for line in lines:
                m = _ITEM.fullmatch(line)
                if m and len(m.group(1)) <= len(first.group(1)):
                    items.append([m.group(3)])
                else:
                    items[-1].append(line.strip())
            body = "".join(f"<li>{_inline(' '.join(' '.join(i).split()))}</li>" for i in items)
            out.append(f"<{tag}>{body}</{tag}>")
        else:
            out.append(f"<p>{_inline(' '.join(' '.join(lines).split()))}</p>")
    return "\n".join(out)


def _html_table(table_id: str, cols: list[list[tuple[str, str, Any]]]) -> str:
    if not cols:
        return ""
    head = "".join(f"<th title='sort'>{html.escape(c[0])}</th>" for c in cols[0])
    body = []
    for row in cols:
        cells = []
        for _, text, value in row:
            v = (
                value
                if isinstance(value, int | float)
                and value is not None
                and (not isinstance(value, float) or math.isfinite(value))
                else None
            )
            attr = f" data-v='{v!r}'" if v is not None else ""
            cells.append(f"<td{attr}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (
        f"<table class='sortable' id='{table_id}'><thead><tr>{head}</tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table>"
    )


SCRIPT = """
function sortTable(table, col, dir) {
  const body = table.tBodies[0], rows = Array.from(body.rows);
  const key = r => { const c = r.cells[col]; return c.dataset.v !== undefined ?
    parseFloat(c.dataset.v) : c.textContent.trim(); };
  rows.sort((a, b) => { const x = key(a), y = key(b);
    const c = (typeof x === 'number' && typeof y === 'number') ? x - y :
      String(x).localeCompare(String(y));
    return dir === 'asc' ? c : -c; });
  rows.forEach(r => body.appendChild(r));
  table.querySelectorAll('th').forEach((h, i) => h.dataset.dir = i === col ? dir : '');
}
document.querySelectorAll('table.sortable').forEach(table => {
  table.querySelectorAll('th').forEach((th, i) => th.addEventListener('click', () =>
    sortTable(table, i, th.dataset.dir === 'desc' ? 'asc' : 'desc')));
});
const m = location.hash.match(/^#sort=([^,]+),(\\d+),(asc|desc)$/);
if (m && document.getElementById(m[1])) sortTable(document.getElementById(m[1]), +m[2], m[3]);
document.body.dataset.ready = 'yes';
"""

STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 2em auto; max-width: 1400px; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 12px; }
th, td { border: 1px solid #ccc; padding: 3px 6px; text-align: left; vertical-align: top; }
th { background: #eef; cursor: pointer; user-select: none; }
th[data-dir=asc]::after { content: ' \\25B2'; } th[data-dir=desc]::after { content: ' \\25BC'; }
tr:nth-child(even) td { background: #fafafa; }
img { max-width: 100%; } code { background: #f3f3f3; padding: 0 3px; }
"""


def _html(rows, summary, refs, by_env, figures, curve_png, notes, ctx) -> str:
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{TITLE}</title><style>{STYLE}</style></head><body>",
        f"<h1>{TITLE}</h1>",
        "<p>Generated by <code>nocgym leaderboard</code> from "
        + ", ".join(f"<code>{html.escape(f)}</code> ({n} episodes)" for f, n in ctx["files"])
        + ". Click a column header to sort. Statistics are over seeds with "
        f"{CONFIDENCE:.0%} bootstrap confidence intervals; <i>normalized</i>: zero policy 0, "
        "reference controller 1; the overall score is the IQM of it over (env, seed).</p>",
        "<h2>Overall</h2>",
        _html_table("overall", [_overall_columns(o) for o in summary]),
    ]
    rankings = _rankings(summary)
    if rankings:
        parts.append(
            "<p>Ranking by IQM normalized score on the envs every policy ran on:</p><ul>"
            + "".join(
                f"<li><code>{html.escape(p)}</code>: {html.escape(order)}</li>"
                for p, order in rankings
            )
            + "</ul>"
        )
    gap = gap_table(rows)
    if gap:
        header, body = gap
        parts.append(
            f"<h2>Hardware gap</h2><p>{_inline(GAP_TEXT)}</p>"
            + _html_table("gap", [[(h, c, c) for h, c in zip(header, line, strict=True)]
                                  for line in body])
        )
    if notes:
        parts.append("<h2>Notes</h2>" + _notes_html(notes))
    for i, (env_id, env_rows) in enumerate(sorted(by_env.items())):
        ordered = _sort_rows(env_rows)
        cols = [_env_columns(r, refs.get((r.env_id, r.profile))) for r in ordered]
        parts += [
            f"<h2 id='env{i}'>{html.escape(env_id)}</h2>",
            *(
                f"<img alt='{html.escape(p)} on {html.escape(env_id)}' title='{html.escape(p)}' "
                f"src='{html.escape(v.as_posix())}'>"
                for p, v in ctx["videos"].get(env_id, {}).items()
            ),
            f"<img alt='score vs compute of {html.escape(env_id)}' "
            f"src='{ctx['rel'](figures[env_id])}'>",
        ]
        if env_id in ctx["pages"]:
            parts.append(
                f"<p>Task, observation and action layout: <a href="
                f"'{ctx['rel'](ctx['pages'][env_id])}'>{html.escape(env_id)}</a></p>"
            )
        if ctx["absent"].get(env_id):
            parts.append(f"<p>{html.escape(_absent_note(ctx['absent'][env_id]))}</p>")
        parts.append(_html_table(f"env{i}-table", cols))
    if curve_png:
        parts += [
            "<h2>Training curves</h2>",
            f"<img alt='learning curves' style='max-width:100%' src='{ctx['rel'](curve_png)}'>",
        ]
    parts.append(
        "<h2>Versions</h2><p>"
        + html.escape("; ".join(f"{k} {', '.join(v)}" for k, v in ctx["versions"].items()))
        + "</p>"
    )
    parts.append(f"<script>{SCRIPT}</script>")
    data = [
        {
            "env_id": r.env_id,
            "profile": r.profile,
            "policy": r.policy,
            "latency": r.latency,
            "success": r.success.as_dict(),
            "return": r.ret.as_dict(),
        }
        for r in rows
    ]
    # The rows as data too, for scripts that read the page; "</" cannot end the block.
    parts.append(
        "<script type='application/json' id='rows'>"
        + json.dumps(data).replace("</", "<\\/")
        + "</script>"
    )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
