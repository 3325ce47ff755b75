"""Every command in the README runs as written, as far as it can without hours of compute: each entry-point command
composes its Hydra config with its exact overrides (the options exist, the config groups and values resolve), each
``make`` target exists, each benchmark script accepts its flags, and the Python examples name the public API. What
the commands then do is exercised by the end-to-end tests of each task, at a small size, and by ``make demo``."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

import usflow
from usflow.cli.common import compose_config
from usflow.cli.main import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SCRIPTS = {script: name for name, (script, _) in COMMANDS.items()}  # train.py → train, ...
CONFIG_OF = {"train": "train", "eval": "eval", "generate": "generate", "import": "import", "scan": "scan"}


def readme_commands() -> list[list[str]]:
    """The shell commands of the README's ``bash`` blocks, continuation lines joined, comments dropped."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", README.read_text(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                commands.append(words)
    return commands


def inline_commands() -> list[list[str]]:
    """Commands quoted in the README's text (``.venv/bin/python X.py ...``), without optional ``[...]`` parts."""
    found = re.findall(r"`(\.venv/bin/python [a-z_]+\.py [^`]*)`", README.read_text())
    return [shlex.split(re.sub(r'\s*\["?[^\]]*\]"?\]?', "", command)) for command in found]


def first_of_sweeps(overrides: list[str]) -> list[str]:
    """A multirun's overrides with each swept ``key=a,b,c`` at its first value (lists ``[a,b]`` stay lists)."""
    out = []
    for override in overrides:
        key, sep, value = override.partition("=")
        if sep and "," in value and not value.startswith(("[", "{")):
            value = value.split(",")[0]
        out.append(f"{key}{sep}{value}")
    return out


def placeholders(overrides: list[str], tmp_path: Path) -> list[str]:
    """``<run>``-style placeholders as a path under ``tmp_path``."""
    return [re.sub(r"<[^>]+>", str(tmp_path / "placeholder"), o) for o in overrides]


def entry_point(words: list[str]) -> tuple[str, list[str]] | None:
    """``(config name, overrides)`` of a ``python X.py ...`` / ``usflow X ...`` command, else ``None``."""
    if words[0].endswith("python") and len(words) > 1 and words[1] in SCRIPTS:
        return CONFIG_OF[SCRIPTS[words[1]]], words[2:]
    if words[0].endswith("usflow") and len(words) > 1 and words[1] in COMMANDS:
        return CONFIG_OF[words[1]], words[2:]
    return None


ALL = readme_commands() + inline_commands()
ENTRY = [(w, entry_point(w)) for w in ALL if entry_point(w)]


def test_the_readme_has_the_commands_a_new_user_needs():
    assert len(ENTRY) >= 40
    joined = [" ".join(w) for w in ALL]
    for needed in ("make demo", "make test", "import.py src=", "task=registration_unlabeled", "ckpt_path=last",
                   "trainer=gpu", "trainer=ddp", "scan.py", "task=segmentation", "task=synthesis", "task=respiratory",
                   "task=needle", "tensorboard"):
        assert any(needed in command for command in joined), needed


@pytest.mark.parametrize("words,entry", ENTRY, ids=[" ".join(w)[:90] for w, _ in ENTRY])
def test_each_entry_point_command_composes_with_its_overrides(words, entry, tmp_path, monkeypatch):
    monkeypatch.setenv("USFLOW_ROOT", str(ROOT))
    name, args = entry
    multirun = "-m" in args
    overrides = [a for a in args if a not in ("-m", "--multirun")]
    if any(a in ("--help", "-h") for a in overrides):
        return  # Hydra's own help
    overrides = placeholders(first_of_sweeps(overrides) if multirun else overrides, tmp_path)
    cfg = compose_config(ROOT / "configs", name, overrides, tmp_path / "out")
    assert cfg is not None
    if name == "train":
        assert cfg.model._target_ and cfg.data._target_ and cfg.trainer._target_


def test_each_make_target_and_tool_exists():
    targets = set(re.findall(r"^([a-z][a-z-]*):", (ROOT / "Makefile").read_text(), re.M))
    tools = [w for w in ALL if not entry_point(w)]
    assert tools
    for words in tools:
        if words[0] == "make":
            assert set(words[1:]) <= targets, words
        elif words[0].startswith(".venv/bin/") and not words[0].endswith("python"):
            assert (ROOT / words[0]).is_file(), words  # the venv's tensorboard / usflow
        elif words[0].endswith("python") and words[1].startswith("bench/"):
            assert (ROOT / words[1]).is_file(), words
        else:
            pytest.fail(f"README command of no known kind: {' '.join(words)}")


BENCH = [w for w in ALL if w[0].endswith("python") and len(w) > 1 and w[1].startswith("bench/")]


@pytest.mark.parametrize("words", BENCH, ids=[" ".join(w)[:90] for w in BENCH])
def test_each_benchmark_command_uses_flags_its_script_has(words, monkeypatch, capsys):
    from tests.conftest import bench_script

    run = bench_script(Path(words[1]).stem, monkeypatch)
    with pytest.raises(SystemExit) as done:
        run("--help")
    assert done.value.code == 0
    help_text = capsys.readouterr().out
    for flag in (w for w in words[2:] if w.startswith("--")):
        assert flag.split("=")[0] in help_text, flag


def test_the_python_examples_name_the_public_api():
    code = "\n".join(re.findall(r"```python\n(.*?)```", README.read_text(), re.S))
    names = set(re.findall(r"usflow\.([a-zA-Z_]+)", code))
    assert names and all(hasattr(usflow, n) for n in names), names - set(dir(usflow))
