"""The ``usflow`` command: its usage lists every entry point, it forwards a command line to the script, and a
wrong command or a missing checkout is one line on stderr."""

import os
import subprocess
import sys

from usflow.cli.main import COMMANDS, main
from usflow.data.format import read_dataset


def test_usage_lists_every_entry_point(capsys):
    assert main([]) == 0 and main(["--help"]) == 0
    out = capsys.readouterr().out
    for name, (script, _) in COMMANDS.items():
        assert f"\n  {name:<9} " in out and script.replace(".py", ".yaml") in out


def test_an_unknown_command_is_one_line(capsys):
    assert main(["fit"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "usflow: unknown command 'fit'; expected one of train, eval, generate, import, scan (usflow --help)"


def test_a_missing_checkout_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("USFLOW_ROOT", str(tmp_path))
    assert main(["train"]) == 2
    assert f"{tmp_path / 'train.py'} not found" in capsys.readouterr().err


def test_a_command_line_reaches_its_script(tmp_path):
    """``python -m usflow generate ...`` is ``python generate.py ...``: the Hydra overrides arrive and it writes."""
    out = tmp_path / "tiny"
    command = [sys.executable, "-m", "usflow", "generate", "dataset=palpation", f"out_dir={out}", "n_sequences=2",
               "image_size=64", "splits={train: 0.5, val: 0.5}", "dataset.sequence_kwargs.n_frames=2",
               f"hydra.run.dir={tmp_path / 'run'}"]
    done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr[-2000:]
    dataset = read_dataset(out)
    assert [len(dataset.split(s)) for s in ("train", "val")] == [1, 1] and len(dataset.split("train")[0]) == 2
