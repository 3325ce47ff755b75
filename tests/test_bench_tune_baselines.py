"""bench/tune_baselines.py on the tiny dataset with a two-setting grid per family."""

import pytest
import torch
import yaml
from hydra.utils import instantiate

from .conftest import bench_script, save_registrar
from .test_entry_points import TINY_PAIRS

FAMILIES = ("dis", "farneback", "classical_chain")


@pytest.fixture
def tune(monkeypatch):
    run = bench_script("tune_baselines", monkeypatch)
    monkeypatch.setattr(run.module, "GRIDS", {"dis": {"finest_scale": [0, 3]}, "farneback": {"winsize": [5, 21]},
                                              "classical_chain": {"refinement_alpha": [1.0, 80.0]}})
    return run


def _section(markdown: str, family: str) -> tuple[str, str, float, list[tuple[str, float, float]]]:
    """The section of ``family``: the settings it names as chosen by EPE and by the criterion, the rank
    correlation, and its rows (setting, EPE, criterion) in order."""
    section = markdown.split(f"### {family}\n")[1].split("###")[0]
    by_epe = section.split("By EPE: ")[1].split(".\n")[0]
    by_criterion = section.split("By criterion: ")[1].split(".\n")[0]
    rho = float(section.split("settings: ")[1].split(".\n")[0])
    rows = [line.split("|")[1:4] for line in section.splitlines() if line.startswith(f"| {family} (")]
    return by_epe, by_criterion, rho, [(name.strip(), float(epe), float(score)) for name, epe, score in rows]


def test_tuning_reports_the_choice_by_epe_and_by_the_criterion(tune, tiny_dataset, tmp_path):
    out = tmp_path / "tuned"
    tune("--methods", *FAMILIES, "--val-forces", "6", "10", "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    validation = (out / "validation.md").read_text()
    chosen = yaml.safe_load((out / "chosen_settings.yaml").read_text())
    assert list(chosen) == list(FAMILIES)
    for family in FAMILIES:
        by_epe, by_criterion, rho, rows = _section(validation, family)
        assert len(rows) == 3 and [e for _, e, _ in rows] == sorted(e for _, e, _ in rows)  # 2 settings + default, best first
        grid = [r for r in rows if "(default)" not in r[0]]
        assert by_epe == min(grid, key=lambda r: r[1])[0] and by_criterion == max(grid, key=lambda r: r[2])[0]
        assert -1.0 <= rho <= 1.0
        assert f"| {family} | {by_epe} | " in validation.split("###")[0]  # the choices table above the sections
        for which, name in (("by_epe", by_epe), ("by_criterion", by_criterion)):
            net = instantiate(chosen[family][which])  # a `net:` entry of a model config, as written
            argument, value = name.split("(")[1].rstrip(")").split("=")
            stage = net.stages[-1] if family == "classical_chain" else net
            key = "alpha" if family == "classical_chain" else argument
            assert stage.config[key] == yaml.safe_load(value)
    assert len(instantiate(chosen["classical_chain"]["by_epe"]).stages) == 3
    test = (out / "test.md").read_text()
    for family in FAMILIES:
        for row in (f"{family} (default)", f"{family} by EPE", f"{family} by criterion"):
            assert f"| {row} | pairs_2N_10N |" in test
    assert "EPE mm" in test and "EPE px: location median" in test and "worst location" in test
    assert (out / "validation_criterion.png").stat().st_size > 0 and (out / "validation_pareto.png").stat().st_size > 0


def test_existing_output_folder_is_left_alone(tune, tiny_dataset, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep")
    with pytest.raises(SystemExit):
        tune("--methods", "dis", "--out", str(out), f"data.root={tiny_dataset}")
    assert (out / "notes.txt").read_text() == "keep"


def test_checkpoints_are_scored_beside_the_families(tune, tiny_dataset, tmp_path, capsys):
    from usflow.models.raft import RAFTRegistrar

    torch.manual_seed(0)
    net = save_registrar(RAFTRegistrar(num_iters=1), tmp_path / "net.pt")
    out = tmp_path / "tuned"
    tune("--methods", "--val-forces", "6", "10", "--checkpoint", net,  # no classical method: the network only
         "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    section = (out / "validation.md").read_text().split("### net")[1]
    assert any(line.startswith("| net |") for line in section.splitlines())
    test = (out / "test.md").read_text()
    assert "| net | pairs_2N_10N |" in test and "dis" not in test
    only = tmp_path / "validation_only"
    tune("--methods", "--val-forces", "6", "--checkpoint", net, "--iters", "2", "--validation-only", "--out", str(only),
         f"data.root={tiny_dataset}", TINY_PAIRS)
    validation = (only / "validation.md").read_text()
    assert "### net" in validation and "| net (2 iterations) |" in validation and not (only / "test.md").exists()
    other = tmp_path / "other"
    other.mkdir()
    twin = save_registrar(RAFTRegistrar(num_iters=1), other / "net.pt")
    for argv, message in (
        (("--methods",), "nothing to score"),
        (("--methods", "--checkpoint", net, twin), "two files share a table name"),
    ):
        with pytest.raises(SystemExit):
            tune(*argv, "--out", str(tmp_path / "bad"))
        assert message in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_grid_changes_replace_one_arguments_values(tune, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "tuned"
    tune("--methods", "dis", "--val-forces", "6", "--grid", "dis.variational_alpha=5.0,50.0",
         "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    text = (out / "validation.md").read_text()
    assert "variational_alpha=5.0" in text and "variational_alpha=50.0" in text
    for bad in ("dis=3", "flownet.x=1", "dis.alpha"):
        with pytest.raises(SystemExit):
            tune("--methods", "dis", "--grid", bad, "--out", str(tmp_path / "bad"))
        assert "--grid" in capsys.readouterr().err
