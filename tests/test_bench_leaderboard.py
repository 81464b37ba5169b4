"""The leaderboard: generated from records alone, and its page renders and sorts."""

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from bench_helpers import TINY

from nocgym.bench import parse_suite, run_suite
from nocgym.cli import main

CHROMIUM = next(
    (c for c in ("chromium-headless-shell", "chromium", "chromium-browser") if shutil.which(c)),
    None,
)


NOTES = """What the numbers are:

- **Machine.** A shared 2-core machine; see `nocgym bench --help`
  and the [suite format](../nocgym/bench/suite.py).
- **Budgets.** *Three* minutes per env.

In order:

1. first
2. second
"""


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    import tomllib

    root = tmp_path_factory.mktemp("board")
    records = root / "records"
    run_suite(
        parse_suite(tomllib.loads(TINY), "tiny"), records / "tiny.jsonl", workers=1, progress=False
    )
    curves = root / "training" / "ppo"
    curves.mkdir(parents=True)
    (curves / "Joint-v0.json").write_text(
        json.dumps(
            {
                "algo": "ppo",
                "env_id": "nocgym/Joint-v0",
                "timesteps": [100, 200],
                "return_mean": [-1.0, -0.5],
                "return_std": [0.1, 0.1],
                "success_rate": [0, 0],
            }
        )
    )
    (root / "out").mkdir()
    (root / "out" / "NOTES.md").write_text(NOTES)
    assert (
        main(
            [
                "leaderboard",
                "--records",
                str(records),
                "--out",
                str(root / "out"),
                "--curves",
                str(root / "training"),
            ]
        )
        == 0
    )
    return root / "out"


def test_one_command_writes_tables_and_figures_from_the_records(board):
    md = (board / "README.md").read_text()
    assert "## nocgym/Joint-v0" in md and "## nocgym/Hexrotor-Hover-v0" in md
    assert "| nominal | reference | none | 1 | 100 % |" in md  # overall, Hexrotor has none
    joint = md.split("## nocgym/Joint-v0")[1].split("##")[0]
    assert joint.index("| reference |") < joint.index("| zero |")  # best first
    for name in ("Joint-v0.png", "Hexrotor-Hover-v0.png", "learning_curves.png"):
        assert (board / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"figures/{name}" in md
    env_page = (board / "envs" / "Joint-v0.md").read_text()
    assert "| `target` | 3 | m |" in env_page and "0.7 kg slider" in env_page
    assert "[Joint-v0](envs/Joint-v0.md)" in md
    page = (board / "index.html").read_text()
    assert page.count("<table class='sortable'") == 3  # overall + one per env
    notes = page.split("<h2>Notes</h2>")[1].split("<h2")[0]
    assert "**" not in notes and "](" not in notes and "`" not in notes
    assert "<li><strong>Machine.</strong> A shared 2-core machine; see <code>nocgym bench" in notes
    assert '<a href="../nocgym/bench/suite.py">suite format</a>' in notes
    assert "<em>Three</em>" in notes and "<ol><li>first</li><li>second</li></ol>" in notes


@pytest.mark.skipif(CHROMIUM is None, reason="needs chromium-headless-shell or chromium")
def test_the_page_renders_and_sorts_in_headless_chromium(board, tmp_path):
    def dom(fragment=""):
        out = subprocess.run(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--dump-dom",
                f"file://{board / 'index.html'}{fragment}",
            ],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        return out.stdout

    page = dom()
    assert 'data-ready="yes"' in page  # the script ran to its end
    assert "<strong>Machine.</strong>" in page and "**" not in page  # notes as Markdown
    # Sorted by the policy column ascending through the URL, as a click would.
    table = dom("#sort=env1-table,0,asc").split('id="env1-table"')[1].split("</table>")[0]
    policies = re.findall(r"<tr><td[^>]*>([a-z]+)</td>", table)
    assert policies == sorted(policies) and len(policies) >= 2
    shot = tmp_path / "page.png"
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--screenshot={shot}",
            "--window-size=1200,1600",
            f"file://{board / 'index.html'}",
        ],
        capture_output=True,
        timeout=120,
        check=True,
    )
    assert shot.stat().st_size > 20_000  # tables and figures drawn, not a blank page


def test_no_records_is_a_clear_error(tmp_path, capsys):
    assert main(["leaderboard", "--records", str(tmp_path), "--out", str(tmp_path)]) == 2
    assert "no records" in capsys.readouterr().err


PUBLISHED = Path(__file__).resolve().parents[1] / "leaderboards"


@pytest.mark.skipif(not (PUBLISHED / "README.md").is_file(), reason="no published leaderboard yet")
def test_the_published_leaderboard_is_what_the_committed_records_give(monkeypatch):
    import tempfile

    from nocgym.bench.leaderboard import write_leaderboard

    monkeypatch.chdir(PUBLISHED.parent)
    # Beside leaderboards/, so that its links to docs/img read the same.
    with tempfile.TemporaryDirectory(dir=PUBLISHED.parent, prefix=".leaderboard-") as out:
        out = Path(out)
        write_leaderboard(
            "leaderboards/records",
            out,
            curves="leaderboards/training",
            notes="leaderboards/NOTES.md",
        )
        for name in ("README.md", "index.html"):
            assert (out / name).read_text() == (PUBLISHED / name).read_text(), (
                f"leaderboards/{name} is out of date: run `nocgym leaderboard`"
            )


class _Structure(HTMLParser):
    """Tags and whitespace-normalized text of an HTML fragment, to compare two renderings."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.events: list[tuple] = []

    def handle_starttag(self, tag, attrs):
        self.events.append(("start", tag, tuple(sorted(attrs))))

    def handle_endtag(self, tag):
        self.events.append(("end", tag))

    def handle_data(self, data):
        text = " ".join(data.split())
        if not text:
            return
        if self.events and self.events[-1][0] == "text":  # one run of text, however split
            self.events[-1] = ("text", f"{self.events[-1][1]} {text}")
        else:
            self.events.append(("text", text))


def structure(fragment: str) -> list[tuple]:
    parser = _Structure()
    parser.feed(fragment)
    return parser.events


MARKDOWN_CASES = [
    NOTES,
    "A paragraph with **bold**, __bold too__, *em*, _em too_ and `a*b*c` code.",
    "Links: [local](envs/Joint-v0.md), [web](https://example.org/a_b?x=1&y=2), [frag](#top).",
    "- one item\n  that goes on\n- **two** with `code`\n- three: 3 * 4 = 12",
    "Snake_case_words stay as they are, 2*3*4 does not; < & > and 'quotes' are text.",
    "### A heading",
    "1. first\n2. second **bold**",
]


@pytest.mark.parametrize("text", MARKDOWN_CASES)
def test_notes_render_as_the_markdown_package_renders_them(text):
    markdown = pytest.importorskip("markdown")
    from nocgym.bench.leaderboard import _notes_html

    expected = markdown.markdown(text)
    if text.startswith("###"):  # the page's own h2 "Notes" sits above: headings move down
        expected = expected.replace("h3>", "h5>")
    assert structure(_notes_html(text)) == structure(expected)


def test_notes_never_carry_markup_or_scripts_from_the_text():
    from nocgym.bench.leaderboard import _notes_html

    page = _notes_html("<script>alert(1)</script> [x](javascript:alert) **<b>**")
    assert "<script" not in page and "javascript:" not in page and "<b>" not in page
    assert page == "<p>&lt;script&gt;alert(1)&lt;/script&gt; x <strong>&lt;b&gt;</strong></p>"


def test_the_published_notes_render_without_raw_markdown():
    from nocgym.bench.leaderboard import _notes_html

    page = _notes_html((PUBLISHED / "NOTES.md").read_text())
    assert "**" not in page and "<strong>" in page and "<li>" in page
    assert "have none yet" not in page  # quadruped MPC exists (action_mode pd_ff)


def test_every_text_of_the_figures_is_at_least_9_points_at_the_saved_dpi(board, monkeypatch):
    """The legends and labels are readable at the size the pages show the figures."""
    import matplotlib.text

    from nocgym.bench import figures
    from nocgym.bench.leaderboard import write_leaderboard

    seen = []
    save = figures._save

    def inspect(fig, path):
        fig.set_dpi(figures.DPI)
        fig.canvas.draw()
        texts = [
            t
            for t in fig.findobj(matplotlib.text.Text)
            if t.get_visible() and t.get_text().strip()
        ]
        legends = [t for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        seen.append((path.name, texts, legends))
        return save(fig, path)

    monkeypatch.setattr(figures, "_save", inspect)
    write_leaderboard(board.parent / "records", board.parent / "again", board.parent / "training")
    assert {name for name, _, _ in seen} >= {"Joint-v0.png", "learning_curves.png"}
    assert figures.DPI >= 100
    for name, texts, legends in seen:
        assert legends, name
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < 9]
        assert not small, (name, small)
        for t in legends:  # drawn at least 9 pt = 12.5 px high at 100 dpi
            height = t.get_window_extent().height
            assert height >= 9 / 72 * figures.DPI * 0.9, (name, t.get_text(), height)
