"""The command line and result files."""

import json

import pytest

from nocgym.cli import main
from nocgym.io import write_json_atomic


def test_demo_writes_figures_and_results(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--profiles", "starleth", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "Analysis and simulation agree" in out
    for name in (
        "fig4_8_step_responses.png",
        "fig4_9_margins.png",
        "fig4_10_sensitivity.png",
        "pd_gains_x3.png",
    ):
        assert (tmp_path / name).stat().st_size > 10_000
    (row,) = json.loads((tmp_path / "paper6.json").read_text())["profiles"]
    assert row["profile"] == "starleth" and not row["x3_settles"]
    assert row["simulated_margin"] == pytest.approx(row["predicted_margin"], rel=0.03)


def test_help_and_unknown_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    assert "demo" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["fly"])
    assert main(["margins"]) == 0
    assert "StarlETH-like, 5 ms" in capsys.readouterr().out


def test_results_are_never_half_written(tmp_path):
    path = tmp_path / "r.json"
    write_json_atomic(path, {"a": 1})
    with pytest.raises(TypeError):
        write_json_atomic(path, {"a": object()})
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
