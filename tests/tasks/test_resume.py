"""Interrupted training resumes exactly: the data order and item randomness, the checkpoints taken on a signal
and every few steps, the random generators, and ``ckpt_path=last`` in the run's own folder; SIGKILL included."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import lightning as L
import pytest
import torch
from torch.utils.data import Dataset

from usflow.cli import train as train_module
from usflow.cli.common import compose_config
from usflow.cli.run_folders import newest_resumable_run, require_unused, resume_checkpoint, run_dir
from usflow.data import sampling
from usflow.data.sampling import ResumableDataLoader, SeededOrder
from usflow.tasks.checkpointing import AtomicCheckpointIO, LatestCheckpoint, TrainingInterrupted, check_training_checkpoint

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
MAX_STEPS = 8
# U-RAFT at 64 px: 5 batches per epoch, validation every 3 batches, last.ckpt every 2 steps
TINY_RUN = ["model=uraft", "recipe=null", "loss=us", "data.test_pair_sets.pairs_2N_22N.deformed_force_n=12.0",
            "logger=csv", "data.batch_size=2", "model.net.num_iters=2", f"trainer.max_steps={MAX_STEPS}",
            "+trainer.val_check_interval=3", "callbacks.latest_checkpoint.every_n_steps=2", "test=false",
            "data.train_crop=48", "data.train_swap=0.5"]


class RandomItems(Dataset):
    """Items that are draws of torch's generator, as a random crop or swap is."""

    def __len__(self):
        return 10

    def __getitem__(self, index):
        return torch.tensor([float(index), float(torch.rand(()))])


def batches(loader):
    return [b.clone() for b in loader]


def test_the_order_is_a_function_of_seed_and_epoch_and_the_items_do_not_touch_the_global_generator():
    loader = ResumableDataLoader(RandomItems(), shuffle=True, seed=7, batch_size=3)
    state = torch.get_rng_state()
    first = batches(loader)
    assert torch.equal(torch.get_rng_state(), state)
    assert sorted(torch.cat(first)[:, 0].tolist()) == list(map(float, range(10)))
    again = batches(ResumableDataLoader(RandomItems(), shuffle=True, seed=7, batch_size=3))
    assert all(torch.equal(a, b) for a, b in zip(first, again))
    loader.order.set_epoch(1)
    assert not torch.equal(torch.cat(batches(loader)), torch.cat(first))
    assert torch.cat(first)[:, 0].tolist() != torch.cat(batches(ResumableDataLoader(RandomItems(), shuffle=True, seed=8, batch_size=3)))[:, 0].tolist()


def test_a_loader_resumed_from_its_state_yields_the_rest_of_the_epoch():
    loader = ResumableDataLoader(RandomItems(), shuffle=True, seed=3, batch_size=3)
    loader.order.set_epoch(2)
    whole = batches(loader)
    consumed = iter(loader)
    next(consumed), next(consumed)
    state = loader.state_dict()
    assert state == {"epoch": 2, "batches": 2}
    resumed = ResumableDataLoader(RandomItems(), shuffle=True, seed=3, batch_size=3)
    resumed.load_state_dict(state)
    rest = batches(resumed)
    assert len(rest) == len(whole) - 2 and all(torch.equal(a, b) for a, b in zip(rest, whole[2:]))
    assert resumed.state_dict() == {"epoch": 2, "batches": len(whole)}
    resumed.order.set_epoch(3)  # the next epoch starts from its beginning
    assert len(batches(resumed)) == len(whole)


def test_each_process_takes_its_share_of_an_epoch_of_equal_length(monkeypatch):
    shares = []
    for rank in (0, 1, 2):
        monkeypatch.setattr(sampling, "_world", lambda rank=rank: (rank, 3))
        order = SeededOrder(10, shuffle=True, seed=1, shard=True)
        shares.append([index for index, _ in order])
        assert len(order) == 4
        assert len(SeededOrder(10, shuffle=False, seed=1)) == 10  # validation: every process sees every item
    assert all(len(s) == 4 for s in shares) and set(sum(shares, [])) == set(range(10))


def test_an_interrupted_checkpoint_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "last.ckpt"
    io = AtomicCheckpointIO()
    io.save_checkpoint({"step": 1}, path)

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("lightning.fabric.plugins.io.torch_io._atomic_save", killed)
    with pytest.raises(KeyboardInterrupt):
        io.save_checkpoint({"step": 2}, path)
    assert torch.load(path, weights_only=True) == {"step": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.ckpt"]


def test_run_folders_of_new_and_resumed_runs(tmp_path):
    runs = tmp_path / "train" / "runs"
    assert run_dir(None, str(runs), "2026-01-02_03-04-05") == f"{runs}/2026-01-02_03-04-05"
    with pytest.raises(FileNotFoundError, match=r"ckpt_path=last: no run in .* has a checkpoints/last.ckpt"):
        run_dir("last", str(runs), "stamp")
    for name, stage in (("2026-01-01_00-00-00", ""), ("2026-01-03_00-00-00", "finetuning/"), ("2026-01-04_00-00-00", None)):
        (runs / name).mkdir(parents=True)
        if stage is not None:
            (runs / name / stage / "checkpoints").mkdir(parents=True)
            (runs / name / stage / "checkpoints" / "last.ckpt").write_bytes(b"x")
            (runs / name / stage / "config.yaml").write_text("{}")
    assert newest_resumable_run(runs) == runs / "2026-01-03_00-00-00"  # the newest without a checkpoint is skipped
    inside = runs / "2026-01-01_00-00-00" / "checkpoints" / "last.ckpt"
    assert run_dir(str(inside), str(runs), "stamp") == str(runs / "2026-01-01_00-00-00")
    assert run_dir(str(tmp_path / "elsewhere.ckpt"), str(runs), "stamp") == f"{runs}/stamp"


def test_a_new_run_never_writes_into_another_runs_folder(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    require_unused(run, None)  # an empty start: nothing to lose
    (run / "checkpoints" / "last.ckpt").write_bytes(b"x")
    with pytest.raises(FileExistsError, match=r"paths.output_dir=.*run: holds another run's outputs \(checkpoints/last.ckpt\)"):
        require_unused(run, None)
    require_unused(run, resume_checkpoint("last", run))  # its own checkpoint: resumed in place
    (run / "results.md").write_text("done")
    with pytest.raises(FileExistsError, match="has finished"):
        require_unused(run, run / "checkpoints" / "last.ckpt")
    with pytest.raises(FileNotFoundError, match=r"ckpt_path=last: no checkpoint .* in "):
        resume_checkpoint("last", tmp_path / "empty")


def _cfg(tiny_dataset, out, *extra):
    return compose_config(CONFIGS, "train", [*TINY_RUN, f"data.root={tiny_dataset}", *extra], out)


def _final(out: Path) -> dict:
    return torch.load(out / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)


def _assert_same_run(a: dict, b: dict):
    assert a["global_step"] == b["global_step"] == MAX_STEPS
    assert a["state_dict"].keys() == b["state_dict"].keys()
    for key in a["state_dict"]:
        assert torch.equal(a["state_dict"][key], b["state_dict"][key]), key
    best = [k for k in a["callbacks"] if k.startswith("ModelCheckpoint")]
    assert [a["callbacks"][k]["best_model_score"] for k in best] == [b["callbacks"][k]["best_model_score"] for k in best]


@pytest.fixture
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def reference_run(tiny_dataset, tmp_path, one_thread):
    out = tmp_path / "uninterrupted"
    metrics = train_module.train(_cfg(tiny_dataset, out))
    return out, metrics


def test_a_run_stopped_by_sigterm_saves_and_resumes_to_the_uninterrupted_result(tiny_dataset, tmp_path, reference_run, monkeypatch):
    reference, reference_metrics = reference_run

    class Terminate(L.Callback):  # SIGTERM in the middle of epoch 0, at a step with no validation due
        def on_train_batch_end(self, trainer, *args):
            if trainer.global_step == 4:
                os.kill(os.getpid(), signal.SIGTERM)

    build = train_module.build_trainer
    monkeypatch.setattr(train_module, "build_trainer", lambda cfg: _with_callback(build(cfg), Terminate()))
    out = tmp_path / "interrupted"
    with pytest.raises(TrainingInterrupted, match="SIGTERM: training stopped at step 4"):
        train_module.train(_cfg(tiny_dataset, out))
    assert _final(out)["global_step"] == 4
    assert not any(isinstance(getattr(signal.getsignal(s), "__self__", None), LatestCheckpoint) for s in LatestCheckpoint.SIGNALS)
    monkeypatch.setattr(train_module, "build_trainer", build)

    metrics = train_module.train(_cfg(tiny_dataset, out, "ckpt_path=last"))
    _assert_same_run(_final(reference), _final(out))
    assert metrics == reference_metrics
    rows = (out / "csv" / "metrics.csv").read_text().splitlines()
    assert rows == (reference / "csv" / "metrics.csv").read_text().splitlines()  # the log continues in place


def _with_callback(trainer, callback):
    trainer.callbacks.insert(0, callback)
    return trainer


def test_a_run_killed_by_sigkill_resumes_from_its_step_checkpoint_to_the_uninterrupted_result(tiny_dataset, tmp_path, reference_run):
    reference, _ = reference_run
    logs = tmp_path / "outputs"
    command = [sys.executable, str(ROOT / "train.py"), *TINY_RUN, f"data.root={tiny_dataset}", f"paths.log_dir={logs}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "USFLOW_ROOT": str(ROOT)}
    job = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while not list(logs.glob("train/runs/*/checkpoints/last.ckpt")):
        assert job.poll() is None, job.stderr.read()[-2000:]
        assert time.monotonic() < deadline, "no step checkpoint within 4 minutes"
        time.sleep(0.05)
    job.send_signal(signal.SIGKILL)
    job.wait()
    (run,) = logs.glob("train/runs/*")
    assert _final(run)["global_step"] < MAX_STEPS  # killed mid-run

    resumed = subprocess.run([*command, "ckpt_path=last"], env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    printed = resumed.stdout + resumed.stderr
    assert printed.count("Seed set to") == 1 and "Tip:" not in printed  # Lightning's lines once, no advertising
    assert "uraft_us: training for 8 steps, resumed from" in printed
    assert list(logs.glob("train/runs/*")) == [run]  # the same folder
    assert (run / ".hydra" / "config.yaml").is_file() and list((run / ".hydra").glob("resumed_*/overrides.yaml"))
    _assert_same_run(_final(reference), _final(run))


def test_ckpt_path_must_be_a_training_checkpoint_of_this_model(tiny_dataset, tmp_path, one_thread):
    cfg = _cfg(tiny_dataset, tmp_path / "run")
    task = train_module.instantiate(cfg.model)
    corrupt = tmp_path / "corrupt.ckpt"
    corrupt.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"ckpt_path=.*corrupt.ckpt: not a readable Lightning checkpoint"):
        check_training_checkpoint(corrupt, task, argument="ckpt_path")
    with pytest.raises(ValueError, match=r"ckpt_path=.*uraft.pt: a weights file without training state"):
        check_training_checkpoint(ROOT / "weights" / "uraft.pt", task, argument="ckpt_path")
    other = tmp_path / "other.ckpt"
    torch.save({"state_dict": {"net.weight": torch.zeros(1)}, "loops": {}, "optimizer_states": [],
                "hyper_parameters": {"name": "unet"}}, other)
    with pytest.raises(ValueError, match=r"a checkpoint of 'unet', not of 'uraft_us'"):
        check_training_checkpoint(other, task, argument="ckpt_path")
    with pytest.raises(FileNotFoundError, match=r"ckpt_path=.*missing.ckpt: no checkpoint"):
        train_module.train(_cfg(tiny_dataset, tmp_path / "run", f"ckpt_path={tmp_path / 'missing.ckpt'}"))


def test_a_user_error_is_one_line_with_status_1_and_recorded_in_the_run_log(tmp_path):
    logs = tmp_path / "outputs"
    command = [sys.executable, str(ROOT / "train.py"), "model=dis", f"data.root={tmp_path / 'no_such_data'}",
               f"paths.log_dir={logs}"]
    done = subprocess.run(command, env={**os.environ, "USFLOW_ROOT": str(ROOT)}, capture_output=True, text=True, timeout=300)
    printed = done.stdout + done.stderr
    assert done.returncode == 1 and "Traceback" not in printed
    (line,) = [text for text in printed.splitlines() if "ERROR" in text]
    assert "no_such_data" in line
    (log,) = logs.glob("train/runs/*/train.log")
    assert "no_such_data" in log.read_text()
