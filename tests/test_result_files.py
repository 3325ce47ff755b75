"""Result files are written atomically and never over an existing one."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from usflow.eval.tables import write_tables  # noqa: E402
from usflow.result_files import partial_path, save_figure, write_atomic, write_csv_atomic, write_text_atomic  # noqa: E402


def test_an_interrupted_writer_leaves_nothing_under_the_real_name(tmp_path):
    path = tmp_path / "sub" / "results.md"

    def interrupted(partial):
        partial.write_text("half a tab")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, interrupted)
    assert not path.exists() and not partial_path(path).exists()
    assert partial_path(path).name == f"results.partial-{os.getpid()}.md"  # the suffix kept: writers choose a format by it


def test_an_existing_result_is_never_written_over(tmp_path):
    path = write_text_atomic(tmp_path / "a.md", "first")
    with pytest.raises(FileExistsError, match=r"a.md: exists; results are never written over"):
        write_text_atomic(path, "second")
    assert path.read_text() == "first"
    assert write_text_atomic(path, "second", overwrite=True).read_text() == "second"


def test_csv_figure_and_tables(tmp_path):
    csv_path = write_csv_atomic(tmp_path / "t.csv", ["a", "b"], [[1, "x,y"], [2.5, ""]])
    assert csv_path.read_text().splitlines() == ["a,b", '1,"x,y"', "2.5,"]
    fig = plt.figure()
    png = save_figure(fig, tmp_path / "f.png")
    assert png.read_bytes()[:4] == b"\x89PNG" and not plt.fignum_exists(fig.number)
    rows = [{"method": "dis", "pair_set": "p", "n_pairs": 3, "epe": 1.25}]
    md, table = write_tables(rows, tmp_path, "results")
    assert table.read_text().splitlines() == ["method,pair_set,n_pairs,epe", "dis,p,3,1.25"]
    with pytest.raises(FileExistsError, match="results.csv: exists"):
        write_tables(rows, tmp_path, "results")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "results.csv", "results.md", "t.csv"]
