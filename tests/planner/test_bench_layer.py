"""``hybrid-planner bench layer``: runs end to end on a small setting, refuses bad options."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planner.cli.main import main


def test_bench_layer_small_run_writes_its_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "layer.json"
    code = main(
        ["bench", "layer", "--parts", "layer", "--size", "200", "--scans", "5", "--json", str(out)]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "ms/scan" in text and "mapless" in text
    data = json.loads(out.read_text())
    lay = data["layer"]
    assert lay["map_cells"] == 40_000 and lay["scans"] == 5
    for k in ("mapped", "mapless"):
        assert lay[k]["update_ms_median"] > 0 and lay[k]["full_inflation_ms"] > 0


@pytest.mark.parametrize(
    "args, words",
    [
        (["--parts", "nope"], "--parts"),
        (["--size", "5"], "--size"),
        (["--worlds", "0"], "--worlds"),
    ],
)
def test_bench_layer_bad_options(
    args: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["bench", "layer", *args])
    err = capsys.readouterr().err
    assert code != 0 and words in err and "Traceback" not in err
