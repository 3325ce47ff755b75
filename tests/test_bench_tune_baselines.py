"""bench/tune_baselines.py on the tiny dataset with a two-setting grid per method."""

import importlib.util
import sys
from pathlib import Path

import pytest
import torch

from .conftest import save_registrar
from .test_entry_points import TINY_PAIRS

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "tune_baselines.py"


@pytest.fixture
def tune(monkeypatch):
    spec = importlib.util.spec_from_file_location("tune_baselines", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "GRIDS", {"dis": {"finest_scale": [0, 3]}, "farneback": {"winsize": [5, 21]}})

    def run(*argv):
        monkeypatch.setattr(sys, "argv", ["tune_baselines.py", *argv])
        module.main()

    return run


def _rows(markdown: str, method: str) -> tuple[str, list[tuple[str, float]]]:
    """The section of ``method``: the setting it names as tuned, and its rows (setting, EPE) in order."""
    section = markdown.split(f"### {method}")[1].split("###")[0]
    tuned = section.split("Tuned: ")[1].split(".\n")[0]
    rows = [line.split("|")[1:3] for line in section.splitlines() if line.startswith(f"| {method} (")]
    return tuned, [(name.strip(), float(epe)) for name, epe in rows]


def test_tuning_picks_the_lowest_validation_error(tune, tiny_dataset, tmp_path):
    out = tmp_path / "tuned"
    tune("--methods", "dis", "farneback", "--val-forces", "6", "10", "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    validation = (out / "validation.md").read_text()
    for method in ("dis", "farneback"):
        tuned, rows = _rows(validation, method)
        epes = [epe for _, epe in rows]
        assert len(rows) == 3 and epes == sorted(epes)  # two grid settings and the default, best first
        assert tuned == rows[0][0]
    test = (out / "test.md").read_text()
    for row in ("dis (default)", "dis tuned", "farneback (default)", "farneback tuned"):
        assert f"| {row} | pairs_2N_10N |" in test
    assert (out / "validation_pareto.png").stat().st_size > 0


def test_existing_output_folder_is_left_alone(tune, tiny_dataset, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep")
    with pytest.raises(SystemExit):
        tune("--methods", "dis", "--out", str(out), f"data.root={tiny_dataset}")
    assert (out / "notes.txt").read_text() == "keep"


def test_chain_alpha_rescores_a_guided_chain_with_other_dis_weights(tune, tiny_dataset, tmp_path):
    from usflow.models.raft import RAFTRegistrar

    torch.manual_seed(0)
    net = RAFTRegistrar(num_iters=1, init_method="dis", init_options={"variational_alpha": 40.0})
    chain = save_registrar(net, tmp_path / "chain.pt")
    out = tmp_path / "tuned"
    tune("--methods", "dis", "--val-forces", "6", "10", "--checkpoint", chain, "--chain-alpha", "1", "400",
         "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    section = (out / "validation.md").read_text().split("### chain")[1]
    rows = {line.split("|")[1].strip(): float(line.split("|")[2]) for line in section.splitlines() if line.startswith("| chain")}
    assert set(rows) == {"chain", "chain, DIS alpha=1", "chain, DIS alpha=400"}
    assert len(set(rows.values())) == 3  # the weight reached DIS: three different flows
    test = (out / "test.md").read_text()
    assert "| chain, DIS alpha=400 | pairs_2N_10N |" in test and "| chain | pairs_2N_10N |" in test


def test_final_refinement_replaces_a_networks_own(tune, tiny_dataset, tmp_path, capsys):
    from usflow.models.raft import RAFTRegistrar

    torch.manual_seed(0)
    net = save_registrar(RAFTRegistrar(num_iters=1, final_refinement=[{"alpha": 5.0}]), tmp_path / "net.pt")
    out = tmp_path / "tuned"
    tune("--methods", "--val-forces", "6", "10", "--checkpoint", net,  # no classical method: the network only
         "--final-refinement", "[]", "[{alpha: 400}]", "[{alpha: 20, gamma: 0}, {alpha: 5}]",
         "--out", str(out), f"data.root={tiny_dataset}", TINY_PAIRS)
    section = (out / "validation.md").read_text().split("### net")[1]
    rows = {line.split("|")[1].strip(): float(line.split("|")[2]) for line in section.splitlines() if line.startswith("| net")}
    specs = ("[]", "[{alpha: 400}]", "[{alpha: 20, gamma: 0}, {alpha: 5}]")
    assert set(rows) == {"net", *(f"net, final {spec}" for spec in specs)}
    assert len(set(rows.values())) == 4  # each refinement reached the flow: four different flows
    test = (out / "test.md").read_text()
    assert "| net, final [] | pairs_2N_10N |" in test and "dis" not in test
    other = tmp_path / "other"
    other.mkdir()
    twin = save_registrar(RAFTRegistrar(num_iters=1), other / "net.pt")
    for argv, message in (
        (("--checkpoint", net, "--final-refinement", "{alpha: 5}"), "expected a YAML list of steps"),
        (("--methods",), "nothing to score"),
        (("--methods", "--checkpoint", net, twin), "two files share a table name"),
    ):
        with pytest.raises(SystemExit):
            tune(*argv, "--out", str(tmp_path / "bad"))
        assert message in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
